"""``prefleet experiment corrections``: thesis 9.3 (Figures 9.3-9.5) and the unified session of 10.2.

* Figure 9.3: lambda 0, 0.5, 0.99, optimal users, 5 training and 20 test tasks;
* Figure 9.4: the naive update (eq. 9.13) against the QP with lambda 0.5, 10 training tasks;
* Figure 9.5: optimal against uniform users, lambda 0.5, 10 training tasks;
* 10.2: the deterministic chapter 5 session with and without corrections, same operators.

All on the Nav2 depot as a state lattice of about 11,000 states and a cost map of about 2,700
cells; ``bench/reports/corrections/`` holds the committed run.
"""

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

from services.cli.reports import finish_report
from shared.experiments.corrections import LEFT, RIGHT, Setup, TrialRecord, build_setup, run_trial
from shared.experiments.unified import SessionRecord, run_session
from shared.lattice import LatticeConfig, build_lattice
from shared.learning.corrections.features import correction_features
from shared.planning import InProcessPlanner
from shared.planning.task import Task
from shared.sites.depot import depot_site

LATTICE = LatticeConfig(step_m=0.87, speeds_mps=(0.0, 0.5, 1.0), max_turn_speed_mps=1.0)
CELL_M = 0.35
# (figure, label, method, lambda, user, training tasks)
CONFIGS = [
    ("9.3", "lambda=0", "qp", 0.0, "optimal", 5),
    ("9.3", "lambda=0.5", "qp", 0.5, "optimal", 5),
    ("9.3", "lambda=0.99", "qp", 0.99, "optimal", 5),
    ("9.4", "naive", "naive", 0.5, "optimal", 10),
    ("9.4", "QP lambda=0.5", "qp", 0.5, "optimal", 10),
    ("9.5", "uniform user", "qp", 0.5, "uniform", 10),
    ("9.4", "QP lambda=0.5, revisiting", "qp", 0.5, "optimal", 10),  # not in the thesis
]
THESIS = {  # final median error (train, test) the thesis reports; None where it gives none
    "lambda=0": (0.09, None),
    "lambda=0.5": (0.01, None),
    "lambda=0.99": (None, None),
    "naive": (0.19, 0.41),
    "QP lambda=0.5": (0.06, 0.07),
    "optimal user": (0.01, 0.02),
    "uniform user": (0.02, 0.03),
    "QP lambda=0.5, revisiting": (None, None),
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("corrections")
    g.add_argument("--correction-trials", type=int, default=24, help="trials per configuration (thesis: 24)")
    g.add_argument("--correction-iterations", type=int, default=20, help="K of Algorithm 7 (thesis: 20)")
    g.add_argument("--unified-sessions", type=int, default=24, help="10.2: sessions per variant")


def chapter_9(args: argparse.Namespace, setup: Setup) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for c, (fig, label, method, lam, user, n_train) in enumerate(CONFIGS):
        for trial in tqdm(range(args.correction_trials), desc=f"Figure {fig} {label}", unit="trial"):
            # the same hidden weights and tasks for every configuration of a trial number
            rng = np.random.default_rng([args.seed, 9, trial, n_train])
            learner_rng = np.random.default_rng([args.seed, 9, trial, n_train, c])
            rec = run_trial(
                setup,
                label=label,
                method=method,
                lam=lam,
                user_kind=user,
                n_train=n_train,
                n_test=20,
                constraints=25,
                iterations=args.correction_iterations,
                rng=rng,
                learner_rng=learner_rng,
                revisit="revisiting" in label,
            )
            rows.append({"figure": fig, "trial": trial, "rec": rec})
    return rows


def unified(args: argparse.Namespace, planner: InProcessPlanner, tasks: list[Task]) -> list[dict[str, Any]]:
    f, g = planner.features, planner.graph
    out = []
    for s in tqdm(range(args.unified_sessions), desc="10.2 unified vs choice-only", unit="session"):
        rng = np.random.default_rng([args.seed, 10, s])
        pick = [tasks[int(i)] for i in rng.choice(len(tasks), 10, replace=False)]
        w_user = np.where(  # chapter 5's simulated users (bench/reports/deterministic)
            f.signs > 0,
            rng.uniform(0, 0.05, f.dim) * float(g.edge_duration.sum()) / 50,
            rng.uniform(0.2, 1.0, f.dim) * f.lower,
        )
        k = args.correction_iterations
        choice = run_session(planner, pick, w_user, budget=k, seed=s, corrections=False)
        both = run_session(planner, pick, w_user, budget=k, seed=s, corrections=True)
        out.append({"session": s, "choice": choice, "unified": both})
    return out


def _quartiles(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.percentile(x, 25, axis=0), np.median(x, axis=0), np.percentile(x, 75, axis=0)


def plot_figure(out: Path, name: str, title: str, curves: dict[str, list[TrialRecord]]) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, part in zip(axes, ("train", "test"), strict=True):
        for i, (label, recs) in enumerate(curves.items()):
            lo, med, hi = _quartiles(np.array([getattr(r, part) for r in recs]))
            x = np.arange(med.size)
            ax.plot(x, med, color=f"C{i}", label=label)
            ax.fill_between(x, lo, hi, color=f"C{i}", alpha=0.15)
        ax.set(title=f"{part}ing tasks", xlabel="iteration k", ylabel="relative error (eq. 9.6 / |Z|)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{title}: median and quartiles over trials")
    fig.tight_layout()
    fig.savefig(out / name, dpi=110)
    plt.close(fig)


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}"


def write_chapter_9(out: Path, rows: list[dict[str, Any]], report: list[str]) -> None:
    with (out / "trials.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["figure", "config", "trial", "iteration", "train_error", "test_error"])
        for r in rows:
            rec = r["rec"]
            for k, (a, b) in enumerate(zip(rec.train, rec.test, strict=True)):
                w.writerow([r["figure"], rec.label, r["trial"], k, f"{a:.6f}", f"{b:.6f}"])
    by: dict[str, list[TrialRecord]] = {}
    for r in rows:
        by.setdefault(r["rec"].label, []).append(r["rec"])
    by["optimal user"] = by["QP lambda=0.5"]
    figures = {
        "9.3": ("figure-9-3.png", "Figure 9.3: lambda", ["lambda=0", "lambda=0.5", "lambda=0.99"]),
        "9.4": ("figure-9-4.png", "Figure 9.4: naive vs QP", ["naive", "QP lambda=0.5", "QP lambda=0.5, revisiting"]),
        "9.5": ("figure-9-5.png", "Figure 9.5: user types", ["optimal user", "uniform user"]),
    }
    summary = []
    for fig, (png, title, labels) in figures.items():
        plot_figure(out, png, title, {k: by[k] for k in labels})
        report += [
            f"### {title} (`{png}`)",
            "",
            "| configuration | median train error before / after | median test error before / after "
            "| trials with final train error 0 | corrections / fine per trial | thesis final median train / test |",
            "|---|---|---|---|---|---|",
        ]
        for label in labels:
            recs = by[label]
            tr, te = np.array([r.train for r in recs]), np.array([r.test for r in recs])
            zero = float(np.mean(tr[:, -1] <= 1e-9))
            corr = np.mean([r.corrections for r in recs])
            fine = np.mean([r.fine for r in recs])
            t_tr, t_te = THESIS[label]
            summary.append(
                [fig, label, np.median(tr[:, 0]), np.median(tr[:, -1]), np.median(te[:, 0]), np.median(te[:, -1]), zero]
            )
            report.append(
                f"| {label} | {np.median(tr[:, 0]):.3f} / **{np.median(tr[:, -1]):.3f}** "
                f"| {np.median(te[:, 0]):.3f} / **{np.median(te[:, -1]):.3f}** | {zero:.0%} "
                f"| {corr:.1f} / {fine:.1f} | {_fmt(t_tr)} / {_fmt(t_te)} |"
            )
        report.append("")
    with (out / "summary.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["figure", "config", "train_before", "train_after", "test_before", "test_after", "share_train_zero"])
        w.writerows([[a, b, *[f"{v:.4f}" for v in rest]] for a, b, *rest in summary])
    uni = by["uniform user"]
    fallbacks = sum(r.fallbacks for r in uni)
    corrections = sum(r.corrections for r in uni)
    updates = [s for recs in by.values() for r in recs if r.label != "naive" for s in r.update_s]
    queries = [s for recs in by.values() for r in recs for s in r.query_s]
    report += [
        f"Uniform users: {fallbacks} of {corrections} corrections fell back to the optimal path because 8 draws "
        "in the box between the learned and the hidden weights gave no path cheaper than the shown one.",
        "",
        f"Time per QP update (all QP trials, median / p95): {np.median(updates):.2f} s / "
        f"{np.percentile(updates, 95):.2f} s (thesis: about 9 s for 2,752 variables); per query (plan the sampled "
        f"task): {np.median(queries) * 1000:.1f} ms (thesis: 11-20 s). `./dev bench corrections` measures both.",
        "",
        "The thesis reports 42 % (optimal) and 31 % (uniform) of trials with a final training error of 0.",
        "",
    ]


def write_unified(out: Path, rows: list[dict[str, Any]], report: list[str]) -> None:
    choice = np.array([r["choice"].errors for r in rows])
    both = np.array([r["unified"].errors for r in rows])
    with (out / "unified.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["session", "variant", "iteration", "best_path_error", "corrections"])
        for r in rows:
            for variant in ("choice", "unified"):
                rec: SessionRecord = r[variant]
                for k, e in enumerate(rec.errors):
                    w.writerow([r["session"], variant, k, f"{e:.6f}", rec.corrections])
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for i, (label, arr) in enumerate((("choice only", choice), ("choices and corrections", both))):
        lo, med, hi = _quartiles(arr)
        x = np.arange(med.size)
        ax.plot(x, arr.mean(axis=0), color=f"C{i}", label=f"{label} (mean)")
        ax.plot(x, med, "--", color=f"C{i}", label=f"{label} (median)")
        ax.fill_between(x, lo, hi, color=f"C{i}", alpha=0.15)
    ax.set(xlabel="answers", ylabel="mean relative error of the best paths (eq. 4.8)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "unified.png", dpi=110)
    plt.close(fig)
    reach_c, reach_u = [], []
    for r in rows:
        target = r["choice"].errors[-1]
        reach_c.append(r["choice"].iterations_to(target))
        reach_u.append(r["unified"].iterations_to(target))
    corr = [r["unified"].corrections for r in rows]
    report += [
        "### 10.2: the unified session against choice-only (`unified.png`)",
        "",
        f"{len(rows)} sessions per variant on the warehouse roadmap with its sample specification (the chapter 5 "
        "set-up of `bench/reports/deterministic`), 10 tasks, pi_minSearch with |L'| = 5, "
        f"{choice.shape[1] - 1} answers, the same hidden weights and tasks for both variants.",
        "",
        "| variant | mean error before | mean error after | median after | answers to reach choice-only's final "
        "error (median / mean) | corrections per session |",
        "|---|---|---|---|---|---|",
        f"| choice only | {choice[:, 0].mean():.4f} | {choice[:, -1].mean():.4f} | {np.median(choice[:, -1]):.4f} "
        f"| {_reach(reach_c)} | 0 |",
        f"| choices and corrections | {both[:, 0].mean():.4f} | {both[:, -1].mean():.4f} "
        f"| {np.median(both[:, -1]):.4f} | {_reach(reach_u)} | {np.mean(corr):.1f} |",
        "",
        "The thesis outlines this framework (10.2) but gives no numbers to compare with.",
        "",
    ]


def run(args: argparse.Namespace, roadmap: tuple[InProcessPlanner, list[Task]]) -> int:
    """``roadmap``: the warehouse roadmap planner and tasks of the deterministic experiments (10.2)."""
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    site = depot_site(n_tasks=8)
    graph = build_lattice(site.grid, LATTICE)
    features = correction_features(graph, CELL_M)
    setup = build_setup(site.grid, graph, features, np.random.default_rng([args.seed, 60]))
    narrow = sum(a.narrow for a in setup.areas)
    rewards = sum(a.weight < 1 for a in setup.areas)
    report = [
        "# Learning from corrections: thesis chapter 9 and the unified session of 10.2",
        "",
        "## Set-up",
        "",
        f"- Lattice: the Nav2 depot, {LATTICE.step_m} m step, 8 headings, speeds {LATTICE.speeds_mps} m/s: "
        f"{graph.n_states:,} states, {graph.n_edges:,} edges (thesis: 11,008 states on a campus map).",
        f"- Cost map: {features.n_cells:,} cells of {CELL_M} m (thesis: 2,752); {features.n_motions} motion "
        f"primitives, heading-invariant (thesis: 7): " + ", ".join(features.motion_names) + ".",
        f"- Hidden weights: {len(setup.areas)} predefined rectangular constraints ({narrow} in narrow passages, "
        f"all penalties; {rewards} rewards in open space), 25 drawn per trial; left turns u* = {LEFT}, right turns "
        f"u* = {RIGHT}, other primitives 1.",
        f"- {args.correction_trials} trials per configuration, K = {args.correction_iterations}, uniform prior "
        "w0 = u0 = 1, eps = 0.01, 20 test tasks; tasks are random pairs of lattice positions at least 6 m apart. "
        "Errors are the mean over tasks of the relative error of eq. 9.6 (the thesis' sum divided by |Z|).",
        "",
    ]
    rows = chapter_9(args, setup)
    write_chapter_9(args.out, rows, report)
    write_unified(args.out, unified(args, *roadmap), report)
    report += [
        "## How this differs from the thesis",
        "",
        "- Map and lattice: the depot (30 x 15 m) instead of the Waterloo campus; our lattice has 8 headings "
        "and 3 speed levels, so 11k states cover ~460 positions and the cost map is finer than the lattice "
        "(cells of 0.35 m, positions 0.87 m apart); the thesis had one cell per position (4 headings).",
        "- The 60 constraints are drawn by a seeded generator (the thesis' were hand-made, unpublished); their "
        "weights (penalties U[2, 5], rewards U[0.1, 0.6]) are our choice, the thesis gives none.",
        "- Uniform users sample the box between learned and hidden weights uniformly (the stationary "
        "distribution of the thesis' random walk in it) and redraw a correction that is not cheaper than the "
        "shown path, which the box does not guarantee.",
        "- Algorithm 7 is run as printed: a task found fine leaves Z for good, even if later corrections change "
        "its optimum; that is why training errors can rise again after reaching 0.",
        "- 10.2 has no experiment in the thesis; the comparison uses the deterministic learner of chapters 4-5 "
        "with an operator who corrects when both shown paths are more than 5 % worse than its optimum.",
        "",
        "## Reading the numbers",
        "",
        "- The thesis gives no initial error; ours (the prior's paths, median 0.12-0.15) is what the learners "
        "start from, so compare the drop and the order of the variants rather than absolute values.",
        "- With 5 training tasks (Figure 9.3) 20 iterations suffice to train every lambda to about 0, so lambda "
        "shows no clear effect here, on the training or the test tasks; the thesis saw lambda 0 stall at 0.09. "
        "With 10 training tasks (Figures 9.4, 9.5) the naive update fits the training tasks as well as the QP but "
        "barely improves the test tasks, the thesis' main finding.",
        "- 'Trials with final train error 0' needs every training task at 0; with 10 tasks all 20 iterations are "
        "used and a task found fine early can lose its optimum later (Algorithm 7 does not revisit it), hence "
        "few trials at exactly 0. With revisiting (`CorrectionsLearner.revisit`, not in the thesis) such a task "
        "returns to Z, at the price of iterations spent on it again.",
        "- QP times include lambda 0.99, whose problem is badly conditioned (regularisation weight 0.01): its "
        "updates take about twice as long as at lambda 0.5 and make most of the p95.",
    ]
    command = (
        f"prefleet experiment corrections --correction-trials {args.correction_trials} --correction-iterations "
        f"{args.correction_iterations} --unified-sessions {args.unified_sessions} --seed {args.seed} --out {args.out}"
    )
    finish_report(args.out, report, command, started)
    return 0


def _reach(answers: list[int | None]) -> str:
    """Median / mean answers to a target over the sessions that reach it, and how many never do."""
    got = np.array([a for a in answers if a is not None], dtype=float)
    never = len(answers) - got.size
    if got.size == 0:
        return "never"
    text = f"{np.median(got):.0f} / {got.mean():.1f}"
    return text + (f" ({never} of {len(answers)} never)" if never else "")
