"""``prefleet experiment probabilistic``: thesis chapters 6, 7 and 10.3 on specifications designed along the tasks.

Runs, on the bundled warehouse as a 4-connected 0.5 m roadmap (parallel edges at 0.5 and 1 m/s):

* chapter 6, Experiments 1-3: MERR (volume and uniform region priors) vs MVR on specifications of
  26, 41 and 52 constraints drawn along two tasks (Experiment 3: 26 and 52), posterior of the
  user's region over 30 iterations (Figures 6.1-6.3);
* chapter 7, *Mobile*: Regret vs Entropy on 18 areas drawn along three tasks (19 weights), three
  start-goal pairs, weight and path error over 10 iterations and the probability of a correct
  answer (Figures 7.3c, 7.4);
* thesis 10.3: sample-free (incremental) vs pre-sampled regret, path error against shortest-path calls;
* 7.4.3: how training path error and weight error predict the path error on held-out tasks.

Everything is seeded; ``bench/reports/probabilistic/`` holds the committed run.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
from tqdm import tqdm

from services.cli import report_probabilistic as rp
from services.cli.reports import finish_report
from shared.experiments.areas import Setup, build_setup, calibrated_beta, unit_sphere_weights
from shared.experiments.corridors import study_mix
from shared.experiments.probabilistic import SessionRecord, simulate
from shared.lattice import RoadmapConfig, build_roadmap
from shared.lattice.graph import MotionGraph
from shared.learning.probabilistic.candidates import within
from shared.learning.probabilistic.learners import LearnerConfig
from shared.learning.probabilistic.users import SimulatedUser
from shared.planning.accuracy import weight_error
from shared.rules.model import RuleKind
from shared.sites.site import Site
from shared.sites.warehouse import WarehouseConfig, generate_warehouse

UNIFORM = "MERR, uniform regions"  # the thesis' region prior, beside the default volume prior
SPECS = (26, 41, 52)  # constraints of the thesis' three chapter 6 specifications (a road counts two)


def add_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("probabilistic")
    g.add_argument("--reps", type=int, default=3, help="chapter 6: repetitions per (spec, task, user weight)")
    g.add_argument("--mobile-trials", type=int, default=200, help="chapter 7 Mobile: trials per strategy")
    g.add_argument("--presample", type=int, default=1000, help="prior weights planned per task for the pools")


def site_and_graph() -> tuple[Site, MotionGraph]:
    site = generate_warehouse(WarehouseConfig(seed=7, n_tasks=40))
    return site, build_roadmap(site.grid, RoadmapConfig(step_m=0.5, speeds_mps=(0.5, 1.0), connectivity=4))


def session(setup: Setup, task: int, cfg: LearnerConfig, user: SimulatedUser, *, k: int, seed: int) -> SessionRecord:
    pool = None if cfg.strategy == "regret-incremental" else setup.pools[task]
    rng = np.random.default_rng(seed)
    return simulate(cfg, setup.oracle(task), user, iterations=k, rng=rng, pool=pool)


def chapter_6(args: argparse.Namespace, site: Site, graph: MotionGraph, rng: np.random.Generator) -> dict[str, Any]:
    setups = {
        n: build_setup(
            site,
            graph,
            mix=study_mix(n, road_constraints=2),
            mode="count",
            n_tasks=2,
            rng=rng,
            presample=args.presample,
            revision=True,
        )
        for n in SPECS
    }
    users = {
        n: [rng.uniform(s.lower, s.upper) for _ in range(3)] for n, s in setups.items()
    }  # three hidden weights per specification (thesis 6.3)
    missed = 0
    for n, s in setups.items():  # O' holds the users' regions (the thesis' O holds every region)
        for t in range(len(s.tasks)):
            found, pool = s.oracle(t).optimal(np.array(users[n])), s.pools[t]
            missed += sum(not within(pool.features, r, pool.scale, pool.tolerance).any() for r in found)
            s.add_paths(t, np.array(users[n]))
    n_users = sum(3 * len(s.tasks) for s in setups.values())
    betas = {n: calibrated_beta(s.pools[0], users[n]) for n, s in setups.items()}
    trials = [
        (n, t, u, r) for n, s in setups.items() for t in range(len(s.tasks)) for u in range(3) for r in range(args.reps)
    ]
    rows: list[dict[str, Any]] = []

    def run(exp: int, k: int, make: Any, cells: list[tuple[str, str, Any]], only: int | None = None) -> None:
        chosen = [tr for tr in trials if only is None or tr[0] == only]
        for c, (label, strategy, extra) in enumerate(tqdm(cells, desc=f"chapter 6 experiment {exp}", unit="cell")):
            for n, t, u, r in chosen:
                user, cfg = make(n, users[n][u], strategy, extra)
                seed = int(np.random.SeedSequence([args.seed, exp, c, n, t, u, r]).generate_state(1)[0])
                rec = session(setups[n], t, cfg, user, k=k, seed=seed)
                rows.append({"experiment": exp, "cell": label, "spec": n, "task": t, "user": u, "rep": r, "rec": rec})

    guarded = args.min_accuracy  # the answerability guard (shared.learning.probabilistic.guard)

    def learner(strategy: str, regions: str, p_hat: float, beta_hat: float) -> LearnerConfig:
        # MVR keeps the current path as the thesis ran it (6.3); MERR keeps it by definition
        return LearnerConfig(
            strategy, p_hat=p_hat, beta_hat=beta_hat, keep_current=True, region_prior=regions, min_accuracy=guarded
        )

    def exp1(n: int, w: np.ndarray, strategy: str, regions: str) -> tuple[SimulatedUser, LearnerConfig]:
        return SimulatedUser(w, "boltzmann", beta=betas[n]), learner(strategy, regions, 0.9, betas[n])

    def exp2(n: int, w: np.ndarray, strategy: str, pr: tuple[float, str]) -> tuple[SimulatedUser, LearnerConfig]:
        return SimulatedUser(w, "accuracy", p=pr[0]), learner(strategy, pr[1], pr[0], betas[n])

    def exp3(n: int, w: np.ndarray, strategy: str, pp: tuple[float, float]) -> tuple[SimulatedUser, LearnerConfig]:
        return SimulatedUser(w, "accuracy", p=pp[0]), LearnerConfig(strategy, p_hat=pp[1], min_accuracy=guarded)

    run(1, 30, exp1, [("MERR", "merr", "volume"), (UNIFORM, "merr", "uniform"), ("MVR", "mvr", "volume")])
    run(
        2,
        30,
        exp2,
        [
            (f"{label} p={p}", s, (p, regions))
            for p in (0.9, 0.8)
            for label, s, regions in (
                ("MERR", "merr", "volume"),
                (UNIFORM, "merr", "uniform"),
                ("MVR", "mvr", "volume"),
            )
        ],
    )
    for n in (26, 52):
        cells = [(f"{n} p={p} p_hat={ph:.2f}", "merr", (p, ph)) for p in (0.7, 0.85) for ph in (p - 0.1, p, p + 0.1)]
        run(3, 20, exp3, cells, only=n)
    return {"setups": setups, "betas": betas, "rows": rows, "missed": missed, "users": n_users}


def chapter_7(args: argparse.Namespace, site: Site, graph: MotionGraph, rng: np.random.Generator) -> dict[str, Any]:
    setup = build_setup(
        site,
        graph,
        mix={RuleKind.AVOID_ZONE: 18},
        mode="length",
        n_tasks=3,
        rng=rng,
        presample=args.presample,
        revision=False,
    )
    d = setup.planner.dim + 1
    probe = [unit_sphere_weights(d, rng) for _ in range(20)]
    # the thesis' Mobile users answered 99 % of the queries right (Fig. 7.4): the same accuracy on a median pair
    beta = float(np.median([calibrated_beta(p, probe, accuracy=0.99) for p in setup.pools]))
    mobile: list[dict[str, Any]] = []
    for strategy, cfg in (
        ("Regret", LearnerConfig("regret", p_hat=0.85, min_accuracy=args.min_accuracy)),
        ("Entropy", LearnerConfig("entropy", beta_hat=beta, min_accuracy=args.min_accuracy)),
    ):
        for trial in tqdm(range(args.mobile_trials), desc=f"chapter 7 {strategy}", unit="trial"):
            trng = np.random.default_rng([args.seed, 7, trial])
            user = SimulatedUser(unit_sphere_weights(d, trng), "boltzmann", beta=beta)
            rec = session(setup, trial % 3, cfg, user, k=10, seed=int(trng.integers(1 << 31)))
            mobile.append({"strategy": strategy, "trial": trial, "rec": rec})
    sample_free: list[dict[str, Any]] = []
    g = args.min_accuracy
    variants = [
        ("pre-sampled (Alg. 6)", LearnerConfig("regret", p_hat=0.85, min_accuracy=g)),
        ("pre-sampled, current kept", LearnerConfig("regret", p_hat=0.85, keep_current=True, min_accuracy=g)),
        ("incremental l=4", LearnerConfig("regret-incremental", p_hat=0.85, per_iteration=4, min_accuracy=g)),
        ("incremental l=8", LearnerConfig("regret-incremental", p_hat=0.85, per_iteration=8, min_accuracy=g)),
    ]
    n_sf = min(args.mobile_trials, 60)
    for label, cfg in variants:
        for trial in tqdm(range(n_sf), desc=f"10.3 {label}", unit="trial"):
            trng = np.random.default_rng([args.seed, 10, trial])
            user = SimulatedUser(unit_sphere_weights(d, trng), "boltzmann", beta=beta)
            rec = session(setup, trial % 3, cfg, user, k=10, seed=int(trng.integers(1 << 31)))
            upfront = 0 if cfg.strategy == "regret-incremental" else args.presample
            sample_free.append({"variant": label, "trial": trial, "rec": rec, "upfront": upfront})
    return {
        "setup": setup,
        "beta": beta,
        "mobile": mobile,
        "sample_free": sample_free,
        "generalization": generalization(setup, rng),
    }


def generalization(setup: Setup, rng: np.random.Generator, users: int = 30, estimates: int = 40) -> dict[str, Any]:
    """Thesis 7.4.3: task 0 trains, the others test; estimates are perturbed user weights."""
    d = setup.planner.dim + 1
    out: dict[str, list[float]] = {"train_path": [], "weight": [], "test_path": []}
    oracles = [setup.oracle(i) for i in range(len(setup.tasks))]
    for _ in tqdm(range(users), desc="7.4.3 generalization", unit="user"):
        w_user = unit_sphere_weights(d, rng)
        best = [float(o.optimal(w_user[None, :])[0] @ w_user) for o in oracles]
        sigma = rng.uniform(0.0, 0.6, estimates)
        est = np.abs(w_user + sigma[:, None] * rng.standard_normal((estimates, d)))
        est[:, -1] = np.maximum(est[:, -1], 0.05 * np.linalg.norm(est, axis=1))
        rows = [o.optimal(est) for o in oracles]  # per task: (estimates, d) features
        errors = np.array([(r @ w_user) / b - 1.0 for r, b in zip(rows, best, strict=True)])  # (tasks, estimates)
        out["train_path"] += errors[0].tolist()
        out["test_path"] += errors[1:].mean(axis=0).tolist()
        out["weight"] += [weight_error(e, w_user) for e in est]
    return out


def run(args: argparse.Namespace) -> int:
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    rng = np.random.default_rng(args.seed)
    site, graph = site_and_graph()
    ch6 = chapter_6(args, site, graph, rng)
    ch7 = chapter_7(args, site, graph, rng)
    command = (
        f"prefleet experiment probabilistic --reps {args.reps} --mobile-trials {args.mobile_trials} "
        f"--presample {args.presample} --min-accuracy {args.min_accuracy:g} --seed {args.seed}"
    )
    finish_report(args.out, rp.write_report(args.out, graph, ch6, ch7), command, started)
    return 0
