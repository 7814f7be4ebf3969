"""MERR on the toy regions (tests/shared/learning/probabilistic/toy.py) and on thesis Fig. 4.3."""

import numpy as np
import pytest

from shared.experiments.probabilistic import PlannerOracle, presampled_pool
from shared.learning.feasible import FeasibleSetLP, LpOptimal
from shared.learning.probabilistic import merr
from shared.learning.probabilistic.candidates import Pool
from shared.learning.probabilistic.learners import Learner, LearnerConfig
from shared.learning.probabilistic.users import SimulatedUser
from tests.shared.learning.probabilistic.toy import F, W, toy_pool
from tests.thesis_example import TASK, example_planner


def test_regions_are_the_weights_each_candidate_is_optimal_for() -> None:
    assert toy_pool().opt.tolist() == [0, 0, 1, 1, 2, 2]


def test_the_region_prior_is_the_regions_share_of_the_weights_or_uniform() -> None:
    pool = Pool.build(F, W[[0, 1, 2, 3, 4, 4, 4, 4]], np.zeros(2), np.ones(2))  # 2, 2 and 4 weights
    assert merr.region_prior(pool).tolist() == [0.25, 0.25, 0.5]
    assert merr.region_prior(pool, "uniform") == pytest.approx([1 / 3] * 3)
    h = (F[0] - F[2])[None, :]  # inside for region 0 only: 0.25 .8, 0.25 .2, 0.5 .2
    assert merr.region_posterior(pool, h, 0.8) == pytest.approx(np.array([0.2, 0.05, 0.1]) / 0.35)


def test_posterior_after_one_and_two_answers_by_hand() -> None:
    pool = toy_pool()
    h1 = (F[0] - F[2])[None, :]  # F0 preferred over F2: inside for region 0, outside for 1 and 2
    assert merr.region_relation(pool, h1)[:, 0].tolist() == [1.0, -1.0, -1.0]
    assert merr.region_posterior(pool, h1, 0.8) == pytest.approx([0.8 / 1.2, 0.2 / 1.2, 0.2 / 1.2])
    h2 = np.vstack([h1, F[2] - F[1]])  # then F2 over F1: inside for regions 0 and 2
    assert merr.region_posterior(pool, h2, 0.8) == pytest.approx(np.array([0.64, 0.04, 0.16]) / 0.84)


def test_a_hyperplane_through_a_region_leaves_it_at_one_half() -> None:
    pool = toy_pool()
    h = np.array([[1.0, -0.9]])  # e: +0.05, f: -0.045 -> region 2 is cut
    assert merr.region_relation(pool, h)[:, 0].tolist() == [1.0, -1.0, 0.0]
    assert merr.region_posterior(pool, h, 0.9) == pytest.approx(np.array([0.9, 0.1, 0.5]) / 1.5)


def test_greedy_query_expected_measure_by_hand() -> None:
    pool = toy_pool()
    uniform = np.full(3, 1 / 3)
    # (0, 1): regions 0 and 2 prefer F0 (p), region 1 does not: m = (.8 + .2 + .8) / 3 = .6 -> .36 + .16
    # (0, 2): only region 0 prefers F0: m = (.8 + .2 + .2) / 3 = .4 -> .16 + .36
    left = merr.expected_left(pool, uniform, 0, 0.8)
    assert left[0] == np.inf and left[1:] == pytest.approx([0.52, 0.52])
    post = merr.region_posterior(pool, (F[2] - F[1])[None, :], 0.8)  # region 1 now unlikely
    assert merr.greedy_new_path(pool, post, 0, 0.8) == 2


def test_merr_with_p_one_keeps_exactly_the_regions_meeting_the_deterministic_feasible_set() -> None:
    """Fig. 4.3: P2 (t 6, phi [1 0]) preferred over P1 (t 4, phi [1 1]) gives w2 >= 2 (thesis Example 2).

    With weights [w1, w2, w_time = 1], P1's region (w2 < 2) lies outside, P2's (w2 > 2, w1 < 2)
    inside, and the detour's (w1 > 2) is cut: likelihoods 0, 1, 1/2. Under the uniform region
    prior the posteriors are 0, 2/3, 1/3; under the volume prior each is weighed by its share of
    the pool's weights. The LP of the deterministic learner (strict preference, eps = 1e-3)
    agrees: F meets P2's and the detour's regions, not P1's.
    """
    planner = example_planner()
    lo, hi = np.array([0.0, 0.0, 1.0]), np.array([8.0, 8.0, 1.0])
    oracle = PlannerOracle(planner, TASK, lo, hi)
    pool = presampled_pool(oracle, 400, np.random.default_rng(3))
    times = sorted(pool.features[:, -1].tolist())
    assert times == [4.0, 6.0, 8.0]
    p1, p2, p0 = (int(np.nonzero(pool.features[:, -1] == t)[0][0]) for t in (4.0, 6.0, 8.0))
    h = (pool.features[p2] - pool.features[p1])[None, :]
    post = merr.region_posterior(pool, h, 1.0, "uniform")
    assert post[[p1, p2, p0]] == pytest.approx([0.0, 2 / 3, 1 / 3])
    counts = np.bincount(pool.opt, minlength=pool.n)[[p1, p2, p0]]
    volume = merr.region_posterior(pool, h, 1.0)
    assert volume[[p1, p2, p0]] == pytest.approx(counts * np.array([0.0, 1.0, 0.5]) / (counts[1] + counts[2] / 2))
    lp = FeasibleSetLP(np.zeros(2), np.full(2, 8.0))
    for n in (p1, p2, p0):
        others = [m for m in range(pool.n) if m != n]
        region = pool.features[n] - pool.features[others]  # c_n(w) <= c_m(w) for all m
        a = np.vstack([h[:, :2], region[:, :2]])
        b = -np.concatenate([h[:, 2] + 1e-3, region[:, 2]])  # strict preference (eps) as in sessions
        meets = isinstance(lp.solve(np.zeros(2), a, b), LpOptimal)
        assert meets == (post[n] > 0), n


def test_the_posterior_of_the_users_region_converges_to_one_in_probability() -> None:
    """Proposition 3 on the toy: p = 0.8 answers, the greedy queries; over 30 seeds."""
    pool = toy_pool()
    w_user = np.array([0.15, 0.85])  # region 0
    at5, at40 = [], []
    for seed in range(30):
        rng = np.random.default_rng(seed)
        learner = Learner(LearnerConfig("merr", p_hat=0.8), rng)
        user = SimulatedUser(w_user, "accuracy", p=0.8)
        current = 2
        for k in range(40):
            pair = learner.query(pool, current, pool.weights[pool.opt == current].mean(axis=0))
            assert pair is not None
            i, j = pair
            if user.prefers_first(F[i], F[j], rng):
                learner.observe(F[i], F[j])
            else:
                learner.observe(F[j], F[i])
                current = j
            if k + 1 in (5, 40):
                (at5 if k + 1 == 5 else at40).append(learner.region_posterior(pool)[0])
    assert np.mean(at40) > 0.95 > np.mean(at5)
    assert np.mean(np.array(at40) > 0.9) >= 0.9


def test_a_region_no_weight_lies_in_is_decided_by_lps_as_brute_force_finds_it() -> None:
    """F3 = [.6, .25] is optimal only in the wedge 4/3 a < b < 1.6 a, where none of the toy's weights lie.

    On a 401 x 401 grid of [0, 1]^2 the weights F3 is optimal for give the exact span of
    ``h . w`` over its region; the LPs must agree, and the region keeps the rule-of-succession
    prior ``1 / (M + 2)`` instead of 0. A candidate no weight can prefer (F4, dominated) is dropped.
    """
    f = np.vstack([F, [0.6, 0.25], [1.0, 1.0]])
    pool = Pool.build(f, W, np.zeros(2), np.ones(2))
    exact = merr.exact_regions(pool)
    assert list(exact) == [3]
    g = np.stack(np.meshgrid(np.linspace(0, 1, 401), np.linspace(0, 1, 401)), -1).reshape(-1, 2)
    inside = g[np.argmin(g @ f.T, axis=1) == 3]
    assert inside.size and np.argmin(f @ exact[3].centre) == 3
    for h in (np.array([1.0, -1.0]), np.array([-1.0, 1.5]), np.array([-2.0, 1.6]), np.array([-1.5, 1.0])):
        lo, hi = exact[3].span(h)
        assert lo == pytest.approx((inside @ h).min(), abs=1e-2) and hi == pytest.approx((inside @ h).max(), abs=1e-2)
        brute = 1.0 if (inside @ h).max() <= 0 else (-1.0 if (inside @ h).min() > 0 else 0.0)
        assert merr.region_relation(pool, h[None, :])[3, 0] == brute
    prior = merr.region_prior(pool)
    m = W.shape[0]
    assert prior == pytest.approx(np.array([2 / m, 2 / m, 2 / m, 1 / (m + 2), 0.0]) / (1 + 1 / (m + 2)))
    assert merr.region_prior(pool, "uniform") == pytest.approx([0.25, 0.25, 0.25, 0.25, 0.0])
    left = merr.expected_left(pool, prior, 2, 0.8)
    assert np.isfinite(left[3]) and left[4] == np.inf  # the LP region may be asked about, the empty one not
    assert merr.region_weight(pool, 3) == pytest.approx(exact[3].centre)
