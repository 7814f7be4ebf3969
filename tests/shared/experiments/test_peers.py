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


def test_the_protocols_merr_is_told_beta_and_the_thesis_constant_accuracy_rows_leave_the_others_unchanged() -> None:
    rows = {m: dict(peer_strategies(5.0, "difference", merr_model=m)) for m in ("logistic", "accuracy", "both")}
    told = {lb: cfg for lb, cfg in rows["logistic"].items() if cfg.strategy == "merr"}
    assert set(told) == {"merr", "merr (uniform regions)"}
    assert all(cfg.user_model == "logistic" and cfg.beta_hat == 5.0 for cfg in told.values())
    assert told["merr (uniform regions)"].region_prior == "uniform" and told["merr"].region_prior == "volume"
    constant = {lb for lb, cfg in rows["accuracy"].items() if cfg.strategy == "merr"}
    assert constant == {"merr (p_hat 0.9)", "merr (p_hat 0.9, uniform regions)"}
    assert all(rows["accuracy"][lb].p_hat == 0.9 and rows["accuracy"][lb].user_model != "logistic" for lb in constant)
    assert set(rows["both"]) == set(rows["logistic"]) | constant
    f, w = public_style_set(60, 3, near_duplicates=4, rng=np.random.default_rng(1), cloud=3000)
    keep = distinct(-f)
    source = CandidateFile(-f[keep], w[keep], -np.ones(3), np.ones(3), "reward", "sphere")
    kw = {"form": "difference", "betas": (5.0,), "trials": 1, "iterations": 2, "samples": 50}
    base = {r.strategy: r.record for r in run_peers("toy", source, **kw)}  # type: ignore[arg-type]
    both = {r.strategy: r.record for r in run_peers("toy", source, merr_model="both", **kw)}  # type: ignore[arg-type]
    assert set(both) == set(base) | {"merr (p_hat 0.9)", "merr (p_hat 0.9, uniform regions)"}
    assert all(both[s] == base[s] for s in base)
    assert both["merr"] != both["merr (p_hat 0.9)"]  # the two models ask differently
