"""Area specifications and the experiment set-ups (random rectangles on the test warehouse)."""

import numpy as np
import pytest

from shared.experiments.areas import calibrated_beta, coverage, random_areas, unit_sphere_weights
from shared.learning.probabilistic.users import SimulatedUser
from shared.sites.warehouse import WarehouseConfig, generate_warehouse
from tests.shared.learning.probabilistic.toy import F, toy_pool


def test_areas_lie_in_the_map_and_cover_a_share_of_it() -> None:
    site = generate_warehouse(WarehouseConfig(width_m=36, height_m=24, seed=5))
    spec = random_areas(site, 12, np.random.default_rng(0))
    assert len(spec.rules) == 12 and len({r.rule_id for r in spec.rules}) == 12
    for r in spec.rules:
        x0, y0, x1, y1 = r.polygon.bounds
        assert 0 <= x0 < x1 <= 36 and 0 <= y0 < y1 <= 24 and 2 - 1e-9 <= x1 - x0 <= 8 + 1e-9
    share = coverage(site, spec)
    assert 0 < share < 1
    assert coverage(site, random_areas(site, 60, np.random.default_rng(0))) > share


def test_unit_sphere_weights_are_positive_unit_vectors_with_a_time_floor() -> None:
    rng = np.random.default_rng(1)
    for _ in range(50):
        w = unit_sphere_weights(19, rng)
        assert np.linalg.norm(w) == pytest.approx(1.0) and (w >= 0).all() and w[-1] >= 0.05 / 1.01


def test_calibrated_beta_answers_a_median_pair_right_nine_times_in_ten() -> None:
    pool = toy_pool()
    w = np.array([0.3, 0.6])
    beta = calibrated_beta(pool, [w])
    gaps = sorted(abs(F[i] @ w - F[j] @ w) for i, j in ((0, 1), (0, 2), (1, 2)))
    user = SimulatedUser(w, "boltzmann", beta=beta)
    cheap, dear = F[2], F[1]  # costs .36 and .6: the median of the gaps .06, .24, .3
    assert abs(cheap @ w - dear @ w) == pytest.approx(gaps[1])
    assert user.prob_correct(cheap, dear) == pytest.approx(0.9)
