"""Box, unit-ball and unit-sphere priors: uniform draws, membership, refusals by index, projections."""

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.learning.probabilistic.posterior import metropolis
from shared.learning.probabilistic.priors import Prior


def test_draws_lie_in_their_prior_and_are_uniform() -> None:
    rng = np.random.default_rng(0)
    box = Prior.box(np.array([0.0, 1.0, -2.0]), np.array([1.0, 1.0, 2.0]))
    b = box.sample(4000, rng)
    assert box.inside(b).all() and (b[:, 1] == 1.0).all() and abs(b[:, 2].mean()) < 0.1
    ball = Prior.named("ball", np.zeros(3), np.ones(3))
    r = np.linalg.norm(ball.sample(4000, rng), axis=1)
    assert (r <= 1).all() and r.mean() == pytest.approx(3 / 4, abs=0.02)  # E|w| = D / (D + 1)
    sphere = Prior.named("sphere", np.zeros(3), np.ones(3))
    s = sphere.sample(4000, rng)
    assert np.allclose(np.linalg.norm(s, axis=1), 1.0) and np.abs(s.mean(axis=0)).max() < 0.05
    assert (s < 0).any() and (s > 0).any()  # mixed signs, unlike the box [0, 1]


def test_a_weight_outside_is_refused_with_its_row() -> None:
    sphere = Prior.named("sphere", np.zeros(2), np.ones(2))
    with pytest.raises(InvalidInput) as err:
        sphere.check(np.array([[1.0, 0.0], [0.6, 0.8], [0.5, 0.5]]), "users")
    assert err.value.field == "users[2]" and "unit sphere" in err.value.expected
    with pytest.raises(InvalidInput, match="prior"):
        Prior("cube", np.zeros(2), np.ones(2))


def test_projections_and_the_first_weight() -> None:
    rng = np.random.default_rng(1)
    sphere, ball = (Prior.named(k, np.zeros(2), np.ones(2)) for k in ("sphere", "ball"))
    assert sphere.project(np.array([3.0, 4.0])).tolist() == pytest.approx([0.6, 0.8])
    assert ball.project(np.array([0.3, 0.4])).tolist() == pytest.approx([0.3, 0.4])
    assert ball.project(np.array([3.0, 4.0])).tolist() == pytest.approx([0.6, 0.8])
    box = Prior.box(np.zeros(2), np.array([2.0, 3.0]))
    assert box.start(rng).tolist() == [2.0, 3.0] and sphere.inside(sphere.start(rng)[None, :]).all()
    steps = sphere.propose(sphere.sample(100, rng), 0.15, rng)
    assert sphere.inside(steps).all()


def test_a_site_prior_draws_penalties_log_uniform_and_its_chains_keep_that_prior() -> None:
    rng = np.random.default_rng(3)
    site = Prior.site(np.array([0.0, -1.0, 1.0]), np.array([100.0, 0.0, 1.0]))  # penalty, lane reward, time
    w = site.sample(6000, rng)
    assert site.inside(w).all() and (w[:, 2] == 1.0).all()
    logs = np.log10(w[:, 0])
    assert logs.min() >= -1.0 - 1e-9 and logs.max() <= 2.0  # three decades below the bound
    assert np.quantile(logs, [0.25, 0.5, 0.75]) == pytest.approx([-0.25, 0.5, 1.25], abs=0.08)
    assert w[:, 1].mean() == pytest.approx(-0.5, abs=0.03)  # the reward stays uniform
    assert not site.inside(np.array([[0.05, -0.5, 1.0]])).any()  # below the floor
    chains = metropolis(lambda x: np.zeros(x.shape[0]), site, site.sample(3000, rng), rng, steps=40)
    assert site.inside(chains).all()  # no likelihood: the walk in log w keeps the log-uniform prior
    assert np.quantile(np.log10(chains[:, 0]), [0.25, 0.5, 0.75]) == pytest.approx([-0.25, 0.5, 1.25], abs=0.12)
    assert site.project(np.array([0.0, -2.0, 1.0])).tolist() == [0.1, -1.0, 1.0]
