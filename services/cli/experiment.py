"""``prefleet experiment deterministic``: thesis Tables 4.2, 4.3, Figure 4.6 and chapter 5 metrics."""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from tqdm import tqdm

from services.cli import experiment_corrections, experiment_peers, experiment_probabilistic
from services.cli.reports import finish_report
from shared.errors import PrefleetError
from shared.experiments.deterministic import Trial, carried, run_multi_task, run_trial
from shared.lattice import RoadmapConfig, build_roadmap
from shared.learning.operators import USER_TYPES
from shared.planning import InProcessPlanner
from shared.planning.task import Task
from shared.rules.features import feature_matrix
from shared.sites.depot import depot_site
from shared.sites.site import Site
from shared.sites.warehouse import WarehouseConfig, generate_warehouse

THESIS_4_2 = {
    "minSearch": [0, 27, 24, 23, 20, 7, 3, 1, 0],
    "vertexSearch": [0, 10, 10, 9, 2, 0, 0, 0, 0],
    "tie": [100, 63, 66, 68, 78, 93, 97, 99, 100],
}
THESIS_4_3 = {
    (5, 0.005): (7, 1, 24.9, 59, 33.1),
    (5, 0.05): (9, 9, 22.3, 66, 40.2),
    (5, 0.5): (4, 1, 8.1, 28, 27.5),
    (10, 0.005): (6, 1, 27.6, 72, 38.3),
    (10, 0.05): (9, 9, 26.1, 72, 34.7),
    (10, 0.5): (12, 1, 9.7, 58, 30.6),
    (20, 0.005): (11, 2, 38.1, 131, 54.0),
    (20, 0.05): (11, 8, 33.5, 113, 42.9),
    (20, 0.5): (11, 1, 15.4, 56, 22.5),
}
J = 30
SETUP_NOTES = [
    "## How this setup differs from the thesis'",
    "",
    "- Graphs: the bundled warehouse and the Nav2 depot as 4-connected roadmaps (0.5 m and 0.35 m) with parallel "
    "edges at 0.5 and 1.0 m/s (thesis 4.1), not the thesis' industrial layouts (3,646 vertices, 12,456 edges).",
    "- Constraints: n penalty constraints drawn at random from each site's rules (avoid zones, speed limits, "
    "wrong-way lanes). Many of them never touch a given task's candidate paths, so fewer of the n matter per "
    "trial than in the thesis' hand-made instances: expect fewer iterations (I) and smaller improvements (Delta C).",
    "- Bounds and users follow the thesis: w_max = t(P_inf) per trial (Lemma 2), Experiment 2 draws "
    "w ~ U[0, lambda w_max]; the thesis gives Table 4.1's users only in words, so their weights are the "
    "fractions of w_max in `shared/learning/operators.py`.",
    "- Counting: I is the number of answered queries until the policy finds no new non-equivalent weight (30 if "
    "never); I10% counts P0 as iteration 0; shortest paths include the per-trial Lemma 2 and optimum plans; "
    "t_mean is wall time per new weight on 2 cores (ms here, s in the thesis).",
    "- Chapter 5 uses simulated users with weights on every constraint (penalties and rewards) instead of the "
    "study's 31 people, so its improvement is not comparable with the study's 14 %.",
]


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("experiment", help=help_text)
    p.add_argument("kind", choices=("deterministic", "probabilistic", "peers", "corrections"))
    p.add_argument("--trials", type=int, default=20, help="trials per table cell")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", type=Path, default=None, help="default: out/experiment-<kind>")
    p.add_argument("--sites", default="warehouse,depot", help="deterministic: the sites to run on")
    experiment_probabilistic.add_arguments(p)
    experiment_peers.add_arguments(p)
    experiment_corrections.add_arguments(p)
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
    if args.kind == "probabilistic":
        return experiment_probabilistic.run(args)
    if args.kind == "peers":
        return experiment_peers.run(args)
    if args.kind == "corrections":
        _, planner, tasks = site_graph("warehouse")
        return experiment_corrections.run(args, (planner, tasks))
    args.out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    report: list[str] = ["# Deterministic specification revision: thesis chapters 4-5 reproduced", ""]
    started = time.perf_counter()
    for name in args.sites.split(","):
        _, planner, tasks = site_graph(name)
        pens = penalty_columns(planner)
        g = planner.graph
        report += [
            f"## {name}: {g.n_states:,}-vertex roadmap, {g.n_edges:,} edges, {pens.size} penalty constraints",
            "",
        ]
        pairs: list[dict[str, Any]] = []
        # Experiment 2 (Tables 4.2, 4.3): both policies on the same trials
        cells = [(n, lam) for n in (5, 10, 20) for lam in (0.005, 0.05, 0.5) if n <= pens.size]
        with tqdm(total=len(cells) * args.trials, desc=f"{name} experiment 2", unit="trial") as bar:
            for n, lam in cells:
                for t in range(args.trials):
                    task = tasks[int(rng.integers(len(tasks)))]
                    cols = np.sort(rng.choice(pens, n, replace=False))
                    seed = int(rng.integers(1 << 30))

                    def draw(w_max: float, seed: int = seed, n: int = n, lam: float = lam) -> np.ndarray:
                        return np.random.default_rng(seed).uniform(0.0, lam * w_max, n)

                    runs = {
                        p: run_trial(planner, task, cols, draw, policy=p, iterations=J)
                        for p in ("minSearch", "vertexSearch")
                    }
                    pairs.append({"n": n, "lambda": lam, "trial": t, **runs})
                    bar.update()
        write_table_4_3(args.out / f"{name}-table-4-3.csv", pairs, report)
        write_table_4_2(args.out / f"{name}-table-4-2.csv", pairs, report)
        # Experiment 1 (Figure 4.6): the three user types of Table 4.1
        curves: dict[tuple[str, str], list[list[float]]] = {}
        with tqdm(total=len(USER_TYPES) * args.trials, desc=f"{name} experiment 1", unit="trial") as bar:
            for kind, (n, (lo, hi)) in USER_TYPES.items():
                n_use = min(n, pens.size)
                for _ in range(args.trials):
                    task = tasks[int(rng.integers(len(tasks)))]
                    cols = np.sort(rng.choice(pens, n_use, replace=False))
                    seed = int(rng.integers(1 << 30))

                    def users(
                        w_max: float, seed: int = seed, n: int = n_use, lo: float = lo, hi: float = hi
                    ) -> np.ndarray:
                        return np.random.default_rng(seed).uniform(lo, hi, n) * w_max

                    for policy in ("minSearch", "vertexSearch"):
                        tr = run_trial(planner, task, cols, users, policy=policy, iterations=J)
                        curves.setdefault((kind, policy), []).append(
                            [*carried(tr.errors_best, J, tr.error0), *carried(tr.errors_shown, J, 0.0)]
                        )
                    bar.update()
        plot_figure_4_6(args.out / f"{name}-figure-4-6.png", curves, name, report)
        # Chapter 5: multi-task sessions, 20 iterations, all constraints
        multi = []
        f = planner.features
        for _ in tqdm(range(max(3, args.trials // 4)), desc=f"{name} chapter 5", unit="session"):
            pick = [tasks[int(i)] for i in rng.choice(len(tasks), min(10, len(tasks)), replace=False)]
            w_user = np.where(
                f.signs > 0,
                rng.uniform(0, 0.05, f.dim) * float(g.edge_duration.sum()) / 50,
                rng.uniform(0.2, 1.0, f.dim) * f.lower,
            )
            multi.append(run_multi_task(planner, pick, w_user, iterations=20, rng=rng))
        write_chapter_5(args.out / f"{name}-chapter-5.csv", multi, report)
    report += [*SETUP_NOTES, ""]
    finish_report(
        args.out, report, f"prefleet experiment deterministic --trials {args.trials} --seed {args.seed}", started
    )
    return 0


def write_table_4_3(path: Path, pairs: list[dict[str, Any]], report: list[str]) -> None:
    rows = []
    for (n, lam), thesis in THESIS_4_3.items():
        trials: list[Trial] = [p["minSearch"] for p in pairs if p["n"] == n and p["lambda"] == lam]
        if not trials:
            continue
        it = np.mean([t.converged_at if t.converged_at is not None else J for t in trials])
        i10 = np.mean([t.iterations_to(0.10) for t in trials])
        dc = np.mean([t.improvement for t in trials])
        sp = np.mean([t.plans for t in trials])
        tm = np.mean([np.mean(t.seconds_per_weight) for t in trials]) * 1000
        rows.append((n, lam, it, i10, dc, sp, tm, *thesis))
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "n",
                "lambda",
                "I",
                "I10",
                "dC_percent",
                "shortest_paths",
                "t_mean_ms",
                "thesis_I",
                "thesis_I10",
                "thesis_dC",
                "thesis_A_star",
                "thesis_t_mean_s",
            ]
        )
        w.writerows(rows)
    report += [
        "### Table 4.3 (pi_minSearch; ours / thesis)",
        "",
        "| n | lambda | I | I10% | Delta C [%] | shortest paths | t_mean |",
        "|---|---|---|---|---|---|---|",
    ]
    for n, lam, it, i10, dc, sp, tm, ti, ti10, tdc, tsp, ttm in rows:
        report.append(
            f"| {n} | {lam} | {it:.1f} / {ti} | {i10:.1f} / {ti10} | {dc:.1f} / {tdc} | {sp:.0f} / {tsp} "
            f"| {tm:.1f} ms / {ttm} s |"
        )
    report.append("")


def write_table_4_2(path: Path, pairs: list[dict[str, Any]], report: list[str]) -> None:
    counts = {"minSearch": [0] * 9, "vertexSearch": [0] * 9, "tie": [0] * 9}
    for p in pairs:
        a = carried(p["minSearch"].costs_best, 9, np.inf)
        b = carried(p["vertexSearch"].costs_best, 9, np.inf)
        for j in range(9):
            if np.isclose(a[j], b[j], rtol=1e-9):
                counts["tie"][j] += 1
            elif a[j] < b[j]:
                counts["minSearch"][j] += 1
            else:
                counts["vertexSearch"][j] += 1
    total = max(len(pairs), 1)
    pct = {k: [100.0 * c / total for c in v] for k, v in counts.items()}
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["row", *[f"j{j + 1}" for j in range(9)]])
        for k, values in pct.items():
            w.writerow([k, *[f"{x:.1f}" for x in values]])
            w.writerow([f"thesis {k}", *THESIS_4_2[k]])
    report += [
        "### Table 4.2 (% of trials with the lower c(P_best) at iteration j; ours / thesis)",
        "",
        "| iteration | " + " | ".join(str(j + 1) for j in range(9)) + " |",
        "|---" * 10 + "|",
    ]
    for k, values in pct.items():
        cells = " | ".join(f"{o:.0f} / {t}" for o, t in zip(values, THESIS_4_2[k], strict=True))
        report.append(f"| {k} | {cells} |")
    report.append("")


def plot_figure_4_6(path: Path, curves: dict[tuple[str, str], list[list[float]]], name: str, report: list[str]) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=110)
    for (kind, policy), rows in curves.items():
        arr = np.array(rows)
        style = "-" if policy == "minSearch" else "--"
        for ax, part in zip(axes, (arr[:, :J], arr[:, J:]), strict=True):
            ax.plot(range(1, J + 1), part.mean(axis=0), style, label=f"{kind} {policy}")
    axes[0].set_title(f"{name}: relative error of P_best (eq. 4.8)")
    axes[1].set_title("relative error of the presented path P^j")
    for ax in axes:
        ax.set_xlabel("iteration j")
        ax.set_yscale("symlog", linthresh=0.01)
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    final = {k: float(np.mean([r[J - 1] for r in v])) for k, v in curves.items()}
    start = {k: float(np.mean([r[0] for r in v])) for k, v in curves.items()}
    report += [
        f"### Figure 4.6: `{path.name}`",
        "",
        "| user | policy | error of P_best at j=1 | at j=30 |",
        "|---|---|---|---|",
    ]
    for (kind, policy), v in final.items():
        report.append(f"| {kind} | {policy} | {start[(kind, policy)]:.3f} | {v:.3f} |")
    report.append("")


def write_chapter_5(path: Path, results: list[Any], report: list[str]) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "iterations",
                "task_time_ratio_initial",
                "task_time_ratio_final",
                "global_time_ratio_initial",
                "global_time_ratio_final",
                "entropy_ratio_initial",
                "entropy_ratio_final",
                "improvement_percent",
            ]
        )
        for r in results:
            w.writerow([r.iterations, *r.task_time_ratio, *r.global_time_ratio, *r.entropy_ratio, r.improvement])
    m = np.array([[*r.task_time_ratio, *r.global_time_ratio, *r.entropy_ratio, r.improvement] for r in results])
    report += [
        "### Chapter 5: multi-task sessions (10 tasks, 20 iterations, Algorithm 4 with |L'| = 5)",
        "",
        "| metric | initial spec (w0) | revised spec (w_final) |",
        "|---|---|---|",
        f"| task time ratio | {m[:, 0].mean():.3f} | {m[:, 1].mean():.3f} |",
        f"| global time ratio | {m[:, 2].mean():.3f} | {m[:, 3].mean():.3f} |",
        f"| entropy ratio | {m[:, 4].mean():.3f} | {m[:, 5].mean():.3f} |",
        f"| cost improvement of the approved paths | | {m[:, 6].mean():.1f} % (thesis user study: 14 %) |",
        "",
    ]
