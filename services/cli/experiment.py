"""``prefleet experiment deterministic``: thesis Tables 4.2, 4.3, Figure 4.6 and chapter 5 metrics."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from services.cli import experiment_control_sets, experiment_corrections, experiment_peers, experiment_probabilistic
from services.cli import report_deterministic as rd
from services.cli.reports import finish_report
from shared.errors import PrefleetError
from shared.experiments.designed import SOURCES, RuleSource
from shared.experiments.deterministic import MultiTaskResult, carried, run_multi_task, run_trial, study_user
from shared.lattice import RoadmapConfig, build_roadmap
from shared.learning.operators import USER_TYPES
from shared.planning import InProcessPlanner
from shared.planning.task import Task
from shared.rules.features import feature_matrix
from shared.sites.depot import depot_site
from shared.sites.site import Site
from shared.sites.warehouse import WarehouseConfig, generate_warehouse

SETUP_NOTES = [
    "## How these set-ups differ from the thesis'",
    "",
    "- Graphs: the bundled warehouse and the Nav2 depot as 4-connected roadmaps (0.5 m and 0.35 m) with parallel "
    "edges at 0.5 and 1.0 m/s (thesis 4.1), not the thesis' industrial layout (3,646 vertices, 12,456 edges).",
    "- Rules, *designed*: per trial, rules drawn on or beside the trial task's fastest path (at most 1 m beside it) "
    "as the thesis' users drew theirs where the tasks pass (`shared/experiments/corridors.py`): avoid zones, "
    "0.5 m/s speed zones and one-way roads (along or against the task, 1/2 each) in the study's median "
    "proportions 13 : 5 : 7 (Table 5.1); each yields one penalty constraint in chapter 4 (a road's reward is "
    "not learned there). Chapter 5 sessions get 21 such rules (the study's median) along their ten tasks, roads "
    "with their rewards. *Its own rules*: the site's specification (the warehouse's sample spec, the depot's "
    "Nav2 keep-out and speed masks and route graph); a chapter 4 trial learns the n penalty constraints nearest "
    "its task's fastest path, a chapter 5 session every constraint.",
    "- Tasks: chapter 4 trials draw a site task at least 8 m long (a transport task); chapter 5 sessions ten tasks "
    "at random. Violations count edges (thesis 4.2.1).",
    "- Bounds and users follow the thesis: w_max = t(P_inf) per trial (Lemma 2), Experiment 2 draws "
    "w ~ U[0, lambda w_max]; the thesis gives Table 4.1's users only in words, so their weights are the "
    "fractions of w_max in `shared/learning/operators.py`.",
    "- Counting: I is the number of answered queries until the policy finds no new non-equivalent weight (30 if "
    "never); I10% counts P0 as iteration 0; shortest paths include the per-trial Lemma 2 and optimum plans; "
    "t_mean is wall time per new weight on 2 shared cores (ms here, s in the thesis).",
    "- Chapter 5 replaces the study's 31 people by simulated participants, a third of each Table 4.1 type, "
    "weighing every penalty by a fraction of the session's Lemma 2 bound and every road's reward by a fraction "
    "of its largest (`study_user` in `shared/experiments/deterministic.py`). w_final is the thesis' "
    "argmax 1.w over the feasible set (5.3.2), which drops every reward no answer holds; the sessions' own "
    "estimate keeps them (column 'rewards kept').",
]


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("experiment", help=help_text)
    p.add_argument("kind", choices=("deterministic", "probabilistic", "peers", "corrections", "control-sets"))
    p.add_argument("--trials", type=int, default=None, help="trials per table cell (control-sets 40, others 20)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", type=Path, default=None, help="default: out/experiment-<kind>")
    p.add_argument("--sites", default="warehouse,depot", help="deterministic: the sites to run on")
    p.add_argument(
        "--rules", default=",".join(SOURCES), help="deterministic: designed (along the tasks) and/or own (the site's)"
    )
    p.add_argument("--sessions", type=int, default=30, help="deterministic: chapter 5 sessions per set-up")
    experiment_probabilistic.add_arguments(p)
    experiment_peers.add_arguments(p)
    experiment_corrections.add_arguments(p)
    experiment_control_sets.add_arguments(p)
    p.set_defaults(run=run)


def site_graph(name: str) -> tuple[Site, InProcessPlanner, list[Task]]:
    """The site, its thesis-scale roadmap planner, and the sample tasks that roadmap can drive."""
    site = depot_site(n_tasks=40) if name == "depot" else generate_warehouse(WarehouseConfig(seed=7, n_tasks=40))
    step = 0.35 if name == "depot" else 0.5
    graph = build_roadmap(site.grid, RoadmapConfig(step_m=step, speeds_mps=(0.5, 1.0), connectivity=4))
    planner = InProcessPlanner(graph, feature_matrix(graph, site.spec, mode="count"))  # thesis 4.2.1
    hard = np.where(planner.features.signs > 0, np.inf, 0.0)
    tasks = []
    for t in site.tasks:  # Lemma 2 needs a path that violates no penalty constraint
        try:
            planner.plan(t, hard)
        except PrefleetError:
            continue
        tasks.append(t)
    return site, planner, tasks


def penalty_columns(planner: InProcessPlanner) -> np.ndarray:
    return np.nonzero(planner.features.signs > 0)[0]


def run(args: argparse.Namespace) -> int:
    args.out = args.out or Path(f"out/experiment-{args.kind}")
    if args.trials is None:
        args.trials = experiment_control_sets.DEFAULT_TRIALS if args.kind == "control-sets" else 20
    if args.kind == "probabilistic":
        return experiment_probabilistic.run(args)
    if args.kind == "control-sets":
        return experiment_control_sets.run(args)
    if args.kind == "peers":
        return experiment_peers.run(args)
    if args.kind == "corrections":
        _, planner, tasks = site_graph("warehouse")
        return experiment_corrections.run(args, (planner, tasks))
    return run_deterministic(args)


def run_deterministic(args: argparse.Namespace) -> int:
    args.out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    report: list[str] = ["# Deterministic specification revision: thesis chapters 4-5 reproduced", ""]
    started = time.perf_counter()
    kinds = [k for k in args.rules.split(",") if k]
    for name in args.sites.split(","):
        site, planner, tasks = site_graph(name)
        g = planner.graph
        for kind in kinds:
            source = RuleSource(name, site, planner, tuple(tasks), kind)
            report += [f"## {source.name}: {g.n_states:,}-vertex roadmap, {g.n_edges:,} edges", ""]
            if kind == "own":
                report += [
                    f"The site's specification: {len(site.spec.rules)} rules, {planner.dim} constraints, "
                    f"{int(np.sum(planner.features.signs > 0))} of them penalties.",
                    "",
                ]
            chapter_4(args, source, rng, report)
            chapter_5(args, source, rng, report)
    report += [*SETUP_NOTES, "", *rd.DIFFERENCES, ""]
    command = (
        f"prefleet experiment deterministic --trials {args.trials} --sessions {args.sessions} "
        f"--sites {args.sites} --rules {args.rules} --seed {args.seed}"
    )
    finish_report(args.out, report, command, started)
    return 0


def chapter_4(args: argparse.Namespace, source: RuleSource, rng: np.random.Generator, report: list[str]) -> None:
    """Experiment 2 (Tables 4.2, 4.3: both policies on the same trials) and Experiment 1 (Figure 4.6)."""
    transport = source.transport_tasks()
    pairs: list[dict[str, Any]] = []
    shares: list[float] = []
    sizes: list[int] = []
    cells = [(n, lam) for n in (5, 10, 20) for lam in (0.005, 0.05, 0.5)]
    with tqdm(total=len(cells) * args.trials, desc=f"{source.name}: experiment 2", unit="trial") as bar:
        for n, lam in cells:
            for t in range(args.trials):
                task = transport[int(rng.integers(len(transport)))]
                inst = source.single_task(task, n, rng)
                shares.append(inst.on_corridor)
                sizes.append(int(inst.columns.size))
                seed = int(rng.integers(1 << 30))

                def draw(w_max: float, seed: int = seed, k: int = inst.columns.size, lam: float = lam) -> np.ndarray:
                    return np.random.default_rng(seed).uniform(0.0, lam * w_max, k)

                runs = {
                    p: run_trial(inst.planner, task, inst.columns, draw, policy=p, iterations=rd.J)
                    for p in ("minSearch", "vertexSearch")
                }
                pairs.append({"n": n, "lambda": lam, "trial": t, **runs})
                bar.update()
    report += [
        f"Chapter 4 trials on {len(transport)} tasks of at least 8 m; constraints learned per trial "
        f"{min(sizes)}-{max(sizes)} (n asked: 5, 10, 20); {np.mean(shares):.0%} of them on or within 1 m of the "
        "trial task's fastest path.",
        "",
    ]
    rd.table_4_3(args.out, source.name, pairs, report)
    rd.table_4_2(args.out, source.name, pairs, report)
    curves: dict[tuple[str, str], list[list[float]]] = {}
    with tqdm(total=len(USER_TYPES) * args.trials, desc=f"{source.name}: experiment 1", unit="trial") as bar:
        for kind, (n, (lo, hi)) in USER_TYPES.items():
            for _ in range(args.trials):
                task = transport[int(rng.integers(len(transport)))]
                inst = source.single_task(task, n, rng)
                seed = int(rng.integers(1 << 30))

                def users(
                    w_max: float, seed: int = seed, k: int = inst.columns.size, lo: float = lo, hi: float = hi
                ) -> np.ndarray:
                    return np.random.default_rng(seed).uniform(lo, hi, k) * w_max

                for policy in ("minSearch", "vertexSearch"):
                    tr = run_trial(inst.planner, task, inst.columns, users, policy=policy, iterations=rd.J)
                    curves.setdefault((kind, policy), []).append(
                        [*carried(tr.errors_best, rd.J, tr.error0), *carried(tr.errors_shown, rd.J, 0.0)]
                    )
                bar.update()
    rd.figure_4_6(args.out, source.name, curves, report)


def chapter_5(args: argparse.Namespace, source: RuleSource, rng: np.random.Generator, report: list[str]) -> None:
    """Multi-task sessions with simulated participants, a third of each Table 4.1 type."""
    results: list[tuple[str, MultiTaskResult]] = []
    kinds = list(USER_TYPES)
    for s in tqdm(range(args.sessions), desc=f"{source.name}: chapter 5", unit="session"):
        pick = [source.tasks[int(i)] for i in rng.choice(len(source.tasks), min(10, len(source.tasks)), replace=False)]
        planner = source.multi_task(pick, rng)
        f = planner.features
        hard = np.where(f.signs > 0, np.inf, 0.0)
        scale = float(np.mean([planner.plan(t, hard).travel_time for t in pick]))  # Lemma 2, per task
        kind = kinds[s % len(kinds)]
        w_user = study_user(kind, f, scale, rng)
        results.append((kind, run_multi_task(planner, pick, w_user, iterations=20, rng=rng)))
    rd.chapter_5(args.out, source.name, results, report)
