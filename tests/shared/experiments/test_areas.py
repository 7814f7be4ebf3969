"""The chapter 6-7 set-ups: specifications designed along the tasks of a small generated warehouse."""

import numpy as np
import pytest

from shared.experiments.areas import LAMBDA, build_setup, calibrated_beta, coverage, unit_sphere_weights
from shared.experiments.corridors import corridors, study_mix, touches
from shared.lattice import RoadmapConfig, build_roadmap
from shared.learning.probabilistic.users import SimulatedUser
from shared.rules.model import RuleKind, Spec
from shared.sites.warehouse import WarehouseConfig, generate_warehouse
from tests.shared.learning.probabilistic.toy import F, toy_pool


@pytest.mark.parametrize("revision", [True, False])
def test_a_setup_designs_its_rules_along_its_tasks_and_bounds_the_weights(revision: bool) -> None:
    site = generate_warehouse(WarehouseConfig(width_m=36, height_m=24, seed=5, n_tasks=8))
    graph = build_roadmap(site.grid, RoadmapConfig(step_m=0.5, speeds_mps=(0.5, 1.0), connectivity=4))
    mix = study_mix(10, road_constraints=2) if revision else {RuleKind.AVOID_ZONE: 6}
    mode = "count" if revision else "length"
    s = build_setup(
        site, graph, mix=mix, mode=mode, n_tasks=2, rng=np.random.default_rng(1), presample=40, revision=revision
    )
    assert len(s.tasks) == 2 and len(s.pools) == 2
    ways = corridors(s.planner, s.tasks)
    assert all(any(touches(r, w, gap=0.0) for w in ways) for r in s.spec.rules)
    assert 0 < s.coverage < 1 and s.coverage == coverage(site, s.spec)
    assert coverage(site, Spec(())) == 0.0
    signs = np.append(s.planner.features.signs, 1)
    if revision:  # time weight 1; penalties in [0, lambda t(P_inf)], rewards in [l, 0]; start at w0 (5.2.2)
        assert s.lower[-1] == s.upper[-1] == 1.0
        hard = np.where(s.planner.features.signs > 0, np.inf, 0.0)
        w_max = max(s.planner.plan(t, hard).travel_time for t in s.tasks)
        assert s.upper[signs > 0][:-1] == pytest.approx(LAMBDA * w_max) and (s.lower[signs < 0] < 0).all()
        assert s.initial is not None and (s.initial == np.where(signs > 0, s.upper, s.lower)).all()
    else:
        assert s.initial is None and (s.upper == 1).all() and s.lower[-1] == 0.05
    for i, pool in enumerate(s.pools):  # the first current path is a candidate of its task's pool
        start = s.initial if s.initial is not None else s.upper
        pool.index_of(s.oracle(i).optimal(start[None, :])[0])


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
