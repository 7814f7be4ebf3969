"""Query-selection benchmark for the probabilistic strategies (thesis 7.5: Regret ~0.3 s, Entropy ~6 s a query).

Two seeded candidate sets: N = 312, D = 4 and N = 1000, D = 19. Candidates lie on a convex
front ``phi_n = 1 - 0.9 w_n / |w_n|`` so candidate n is (close to) optimal for its own weight
``w_n``; the pool holds those N weights. After 10 answers of a Boltzmann user to random pairs,
per strategy: the median time to choose the next query (posterior already updated) and the
median time of the posterior update itself (MVR and entropy: 100 Metropolis-Hastings samples, from scratch;
MERR: the region posterior; regret: the posterior over the pool's weights). Targets at N = 312:
regret <= 30 ms, information gain <= 200 ms, every posterior update after 10 answers <= 50 ms.
The last line is the ratio of the thesis' times to ours.
Run: ``./dev bench queries``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from shared.learning.probabilistic.candidates import Pool
from shared.learning.probabilistic.learners import STRATEGIES, Learner, LearnerConfig
from shared.learning.probabilistic.users import SimulatedUser

THESIS_S = {"regret": 0.3, "entropy": 6.0}
TARGET_QUERY_S = {"regret": 0.030, "entropy": 0.200}
TARGET_UPDATE_S = 0.050
REPEATS = 15


def front(n: int, d: int, seed: int) -> Pool:
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.05, 1.0, (n, d))
    features = 1.0 - 0.9 * w / np.linalg.norm(w, axis=1, keepdims=True)
    return Pool.build(features, w, np.zeros(d), np.ones(d))


def median_s(fn: Callable[[], object], repeats: int = REPEATS) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def answered(pool: Pool, strategy: str, seed: int) -> Learner:
    rng = np.random.default_rng(seed)
    learner = Learner(LearnerConfig(strategy, beta_hat=10.0, posterior_samples=100), rng)
    user = SimulatedUser(rng.uniform(0.05, 1.0, pool.dim), "boltzmann", beta=10.0)
    for _ in range(10):
        i, j = rng.choice(pool.n, 2, replace=False)
        if user.prefers_first(pool.features[i], pool.features[j], rng):
            learner.observe(pool.features[i], pool.features[j])
        else:
            learner.observe(pool.features[j], pool.features[i])
    return learner


def update_fn(learner: Learner, pool: Pool) -> Callable[[], object]:
    s = learner.config.strategy
    if learner.config.sampled:

        def mh() -> object:
            learner.forget_samples()  # a fresh posterior from 10 answers, as after a restart
            return learner.samples(pool)

        return mh
    if s == "merr":
        return lambda: learner.region_posterior(pool)
    return lambda: learner.pool_posterior(pool)


def main() -> None:
    argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    ).parse_args()  # --help; no options
    results: dict[tuple[int, str], tuple[float, float]] = {}
    for n, d in ((312, 4), (1000, 19)):
        pool = front(n, d, seed=n)
        print(f"N = {n}, D = {d}: {len(set(pool.opt.tolist()))} regions among the pool's {n} weights")
        print(f"  {'strategy':<20}{'query (ms)':>12}{'posterior update (ms)':>24}")
        for strategy in STRATEGIES:
            learner = answered(pool, strategy, seed=1)
            w_cur = pool.weights[0]
            update = median_s(update_fn(learner, pool), 7)
            query = median_s(
                lambda learner=learner, w_cur=w_cur, pool=pool: learner.query(pool, 0, w_cur),
                7 if n > 312 else REPEATS,
            )
            results[(n, strategy)] = (query, update)
            print(f"  {strategy:<20}{query * 1e3:>12.1f}{update * 1e3:>24.1f}")
    print()
    ok = True
    for strategy, target in TARGET_QUERY_S.items():
        q = results[(312, strategy)][0]
        met = q <= target
        ok &= met
        verdict = "met" if met else "MISSED"
        print(f"target {strategy} query at N = 312 <= {target * 1e3:.0f} ms: {q * 1e3:.1f} ms ({verdict})")
    worst = max(results[(312, s)][1] for s in STRATEGIES)
    met = worst <= TARGET_UPDATE_S
    ok &= met
    print(
        f"target posterior update after 10 answers <= 50 ms (N = 312, slowest strategy): {worst * 1e3:.1f} ms "
        f"({'met' if met else 'MISSED'})"
    )
    print("all targets met" if ok else "some targets missed")
    ratios = ", ".join(
        f"{s} {THESIS_S[s] / results[(312, s)][0]:.0f}x "
        f"(thesis {THESIS_S[s]:g} s, ours {results[(312, s)][0] * 1e3:.1f} ms)"
        for s in THESIS_S
    )
    print(f"ratio thesis / ours at N = 312: {ratios}")


if __name__ == "__main__":
    main()
