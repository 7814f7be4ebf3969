"""The peers' protocol and the public-style candidate sets it runs on."""

import numpy as np

from shared.experiments.peers import peer_strategies, public_style_set, run_peers
from shared.learning.probabilistic.candidates import CandidateFile, distinct


def test_a_public_style_set_has_negative_rewards_near_duplicates_and_optimal_candidates() -> None:
    f, w = public_style_set(120, 4, near_duplicates=10, rng=np.random.default_rng(0), cloud=5000)
    assert f.shape == w.shape and (f < 0).mean() > 0.3 and (f > 0).any()
    assert np.allclose(np.linalg.norm(w, axis=1), 1.0) and (w < 0).any()
    kept = distinct(f)
    assert f.shape[0] - kept.size == 10  # the twins collapse at the default tolerance
    best = np.argmax(w @ f.T, axis=1)  # rewards: each candidate is (up to its twin) the maximizer for its weight
    assert np.abs((f[best] - f) @ np.ones(4)).max() < 1e-4


def test_every_strategy_meets_the_same_unit_sphere_users() -> None:
    f, w = public_style_set(60, 3, near_duplicates=4, rng=np.random.default_rng(1), cloud=3000)
    keep = distinct(-f)
    source = CandidateFile(-f[keep], w[keep], -np.ones(3), np.ones(3), "reward", "sphere")
    runs = run_peers("toy", source, form="difference", betas=(5.0,), trials=2, iterations=2, samples=50)
    labels = [label for label, _ in peer_strategies(5.0, "difference")]
    assert [r.strategy for r in runs] == labels * 2
    random = next(cfg for label, cfg in peer_strategies(5.0, "difference") if label == "random")
    assert random.user_model == "logistic" and random.beta_hat == 5.0
    for r in runs:
        rec = r.record
        assert len(rec.alignment) == len(rec.relative_reward) == 2
        assert min(rec.path_error) >= 0 and all(0 <= x <= 1 for x in rec.relative_reward)


def test_merr_model_adds_or_swaps_merr_rows_and_leaves_the_other_rows_unchanged() -> None:
    labels = {m: [label for label, _ in peer_strategies(5.0, "difference", merr_model=m)] for m in ("accuracy", "both")}
    assert "merr (logistic)" not in labels["accuracy"] and labels["both"] == [*labels["accuracy"], "merr (logistic)"]
    merrs = [
        (lb, cfg) for lb, cfg in peer_strategies(5.0, "difference", merr_model="logistic") if cfg.strategy == "merr"
    ]
    assert [lb for lb, _ in merrs] == ["merr (logistic)"] and merrs[0][1].beta_hat == 5.0
    f, w = public_style_set(60, 3, near_duplicates=4, rng=np.random.default_rng(1), cloud=3000)
    keep = distinct(-f)
    source = CandidateFile(-f[keep], w[keep], -np.ones(3), np.ones(3), "reward", "sphere")
    kw = {"form": "difference", "betas": (5.0,), "trials": 1, "iterations": 2, "samples": 50}
    base = {r.strategy: r.record for r in run_peers("toy", source, **kw)}  # type: ignore[arg-type]
    both = {r.strategy: r.record for r in run_peers("toy", source, merr_model="both", **kw)}  # type: ignore[arg-type]
    assert set(both) == set(base) | {"merr (logistic)"}
    assert all(both[s] == base[s] for s in base)
