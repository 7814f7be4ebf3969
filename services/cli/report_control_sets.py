"""Tables, CSV files and figures of ``prefleet experiment control-sets``, with the thesis' numbers beside ours."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from shared.control_sets.demonstrations import DRIVERS
from shared.experiments.control_sets import TrialResult

LABELS = {
    ("learned", False): "(B, w_hat)",
    ("learned", True): "(E, w_hat)",
    ("naive", False): "(B, w_naive)",
    ("naive", True): "(E, w_naive)",
}
THESIS_OVERALL = {
    "training": {
        "(B, w_hat)": "1.16 / 1.02",
        "(E, w_hat)": "1.34 / 1.13",
        "(B, w_naive)": "1.81 / 1.52",
        "(E, w_naive)": "slightly above (B, w_naive)",
    },
    "test": {"(B, w_hat)": "-", "(E, w_hat)": "1.38 / 1.17", "(B, w_naive)": "1.72 / 1.31", "(E, w_naive)": "-"},
}
THESIS_PER_K = {
    "training": "cautious: mean t-error at most 1.1 for every k; aggressive: about 2.2 at k = 25 with a large spread, "
    "comparable to the others at k = 100; moderate: mean at most 1.5. Median speed-up about 35 at k = 25 for all "
    "three users, at least 10 at k = 100 (Figure 8.4).",
    "test": "mean t-error comparable to training, rising with smaller k for the cautious user; aggressive highest, "
    "mean 1.8 at k = 50. Median speed-up about 30 at k = 25, above 10 at k = 100 (Figure 8.5).",
}


def setup_notes(setup: Any, usable: int, per_start: str) -> list[str]:
    """How this set-up differs from the thesis', and why."""
    return [
        "## How this set-up differs from the thesis'",
        "",
        "- Trajectories: cubic Bezier paths (4 tangent lengths) times quintic speed profiles (7 durations), not "
        "clothoids: one clothoid between two poses has no free parameter, and the clothoid family that trades "
        "curvature for length needs root finding per connection; the Bezier family gives the same trade-off in "
        "closed form (`shared/control_sets/trajectories.py`).",
        "- Features: travel time and the integrated squares of longitudinal and lateral acceleration, so a path's "
        "cost is the sum of its edges' (Dijkstra and eq. 3.1 stay exact); peak accelerations are kept as maximum "
        "features (eq. 8.3) to describe a style. Each feature is divided by its median over all feasible "
        "trajectories. The thesis names the three features but not their form.",
        f"- Dynamic limits (1.5 m/s^2 longitudinal, 2 m/s^2 lateral, no cusp, no speed above 1.5 m/s) leave {usable} "
        f"of the 4,032 connections ({per_start} per start); the thesis has 'up to 672' per start. The box is x 1..4, "
        "y -3..3 (4 x 7 x 24 = 672, the thesis' count); the t-error of a set (eq. 3.1) is over paths inside it.",
        "- k counts connections per start (each of the 6 start classes), the reading under which k = 25 reaches "
        "every state of the box: the greedy needs 6 to 11 per start for that alone, so 25 over all six starts "
        "cannot. `./dev bench control_sets` also reports k = 17 per start (100 in all).",
        f"- The MKSCS: the MILP of 8.2.5 is exact (tested against brute force) but here it has up to 400,000 "
        f"variables and HiGHS does not finish on this machine. It is tried with a {setup.milp_seconds:g} s limit "
        f"when it has at most {setup.milp_max_variables:,} variables; every other set is the better (lower tau) of "
        "two heuristics, the greedy spanner (pairs in order of their reference cost, the direct connection "
        "first) and the set-cover spanner (each round, per start class, the connection that brings the most "
        "pairs within the threshold; `shared/control_sets/cover.py`). Most sets are therefore heuristic sets "
        "whose tau bounds the MKSCS' from above. A lower tau is a better worst case over the box's start-state "
        "pairs, not a lower error on every task: the tasks' longer paths rarely need the pair that sets tau.",
        "- The cautious user's t-error at small k (`t-error.md` here, `./dev bench control_set_errors`, true "
        "weights): the acceleration features are integrated squares, so a speed change over 1 m costs 3.4x the same "
        "change over 4 m, and a small set must compose what one long trajectory of `B` does. With the true weights "
        "the cautious training tasks are at 1.36 / 1.06 / 1.01 at k = 25 / 50 / 100; a swap search that lowers the "
        "sets' tau by up to 17 % moves the tasks' error by at most 0.06.",
        "- Users: weights (1, 0.1, 0.1), (0.1, 1, 1), (0.5, 0.5, 0.5) on the normalised features; the thesis "
        "describes them in words only. sigma = 0.1 and 0.05 are standard deviations per normalised feature (the "
        "thesis says covariance).",
        "- The estimate multiplies the demonstrations' likelihoods (the posterior given all of them); eq. 8.10 as "
        "printed averages per-demonstration posteriors, whose weight error is shown beside. Both are "
        "self-normalised over the N prior samples.",
        "- Environments: three layouts of our own (the thesis does not give Figure 8.2's), 1 m cells, speeds 0.5, "
        "1, 1.5 m/s, obstacles inflated by 0.3 m.",
        f"- Trials: {setup.trials} per user (thesis 40).",
        "- Planning time: CPU time of our planner per plan on the precomputed lattice, edge costs computed "
        "beforehand. Its edges were collision-checked when the lattice was built, so a scanned edge costs a memory "
        "read, and heap pushes, which fall far less than the edges (1.4-2.1x fewer at k = 100), weigh as much: "
        "the speed-up stays below the edge ratio (last column). A planner that generates and collision-checks each "
        "state's primitives when it expands it (`./dev bench control_sets`, `speed-up.md` here) gains about the "
        "ratio of connections per start, 3.7 at k = 100 and 14.6 at k = 25 for our 366 feasible connections per "
        "start (thesis: up to 672). The thesis' speed-ups exceed its connection ratios (35x at k = 25, where "
        "672 / 25 = 27).",
        "",
    ]


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def _group(tasks: list[dict[str, Any]], env: str) -> list[dict[str, Any]]:
    return [r for r in tasks if (r["environment"] == "training") == (env == "training")]


def _speedups(tasks: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each E-row with ``speedup`` (planner) and ``search_speedup`` (compiled search alone): the time on
    B over that on E for the same plan."""
    full = {(r["trial"], r["user"], r["method"], r["task"]): r for r in tasks if r["k"] == 0}
    out = []
    for r in tasks:
        if r["k"] > 0 and np.isfinite(r["plan_ms"]):
            b = full[(r["trial"], r["user"], r["method"], r["task"])]
            speed = b["plan_ms"] / max(r["plan_ms"], 1e-6)
            out.append({**r, "speedup": speed, "search_speedup": b["search_ms"] / max(r["search_ms"], 1e-6)})
    return out


def _stats(values: list[float]) -> tuple[str, int]:
    v = np.asarray(values, dtype=np.float64)
    finite = v[np.isfinite(v)]
    if finite.size == 0:
        return "-", int(v.size)
    return f"{finite.mean():.2f} / {np.median(finite):.2f}", int(v.size - finite.size)


def overall_table(tasks: list[dict[str, Any]], report: list[str]) -> None:
    report += [
        "| environment | control set | ours: mean / median | unreachable | thesis: mean / median |",
        "|---|---|---|---|---|",
    ]
    for env in ("training", "test"):
        rows = _group(tasks, env)
        for (method, learned_set), label in LABELS.items():
            sel = [r["error"] for r in rows if r["method"] == method and (r["k"] > 0) == learned_set]
            stat, bad = _stats(sel)
            report.append(f"| {env} | {label} | {stat} | {bad} | {THESIS_OVERALL[env][label]} |")
    report.append("")


def per_k_table(tasks: list[dict[str, Any]], ks: tuple[int, ...], report: list[str]) -> None:
    sped = _speedups([r for r in tasks if r["method"] == "learned"])
    report += [
        "| environment | user | k | t-error mean / median (E, w_hat) | planner speed-up median (min-max) "
        "| search alone | edges E / B |",
        "|---|---|---|---|---|---|---|",
    ]
    for env in ("training", "test"):
        rows = _group(sped, env)
        for user in (d.name for d in DRIVERS):
            for k in ks:
                sel = [r for r in rows if r["user"] == user and r["k"] == k]
                if not sel:
                    continue
                stat, _ = _stats([r["error"] for r in sel])
                sp = np.array([r["speedup"] for r in sel])
                ss = np.median([r["search_speedup"] for r in sel])
                full = [r["edges"] for r in _group(tasks, env) if r["user"] == user and r["k"] == 0]
                report.append(
                    f"| {env} | {user} | {k} | {stat} | {np.median(sp):.1f} ({sp.min():.1f}-{sp.max():.1f}) "
                    f"| {ss:.1f} | {np.mean([r['edges'] for r in sel]) / np.mean(full):.3f} |"
                )
    report += ["", f"- Thesis, training: {THESIS_PER_K['training']}", f"- Thesis, test: {THESIS_PER_K['test']}", ""]


def solver_table(sets: list[dict[str, Any]], ks: tuple[int, ...], report: list[str]) -> None:
    report += [
        "| k | weights | sets | tau mean / median | greedy tau mean / median | set-cover lower | found by MILP "
        "| MILP optimal | too large for the MILP | MILP gap mean | heuristic tau where the MILP improved it |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for k in ks:
        for method in ("learned", "naive"):
            sel = [s for s in sets if s["k"] == k and s["method"] == method]
            tau, _ = _stats([s["t_error"] for s in sel])
            greedy, _ = _stats([s["greedy_t_error"] for s in sel])
            cover = sum(s["cover_t_error"] < s["greedy_t_error"] for s in sel)
            milp = [s for s in sel if s["solver"] == "milp"]
            tried = [s for s in sel if s["status"] != "too_large"]
            gap = f"{np.mean([s['gap'] for s in tried]):.1%}" if tried else "-"
            imp = (
                ", ".join(f"{min(s['greedy_t_error'], s['cover_t_error']):.3f} -> {s['t_error']:.3f}" for s in milp[:4])
                or "-"
            )
            report.append(
                f"| {k} | {method} | {len(sel)} | {tau} | {greedy} | {cover} | {len(milp)} "
                f"| {sum(s['status'] == 'optimal' for s in sel)} | {sum(s['status'] == 'too_large' for s in sel)} "
                f"| {gap} | {imp} |"
            )
    report.append("")


def estimate_table(estimates: list[dict[str, Any]], report: list[str]) -> None:
    report += [
        "| user | weights | w_hat mean | weight error (eq. 7.3) joint | eq. 8.10 averaged | naive "
        "| effective samples |",
        "|---|---|---|---|---|---|---|",
    ]
    for d in DRIVERS:
        sel = [e for e in estimates if e["user"] == d.name]
        if not sel:
            continue
        w = np.mean([e["w_hat"] for e in sel], axis=0)
        mean = {key: np.mean([e[key] for e in sel]) for key in sel[0] if key.startswith(("weight_", "effective"))}
        report.append(
            f"| {d.name} | {list(d.weights)} | [{', '.join(f'{v:.2f}' for v in w)}] | {mean['weight_error']:.3f} "
            f"| {mean['weight_error_average']:.3f} | {mean['weight_error_naive']:.3f} "
            f"| {mean['effective_samples']:.1f} |"
        )
    report.append("")


def _boxes(ax: Any, data: dict[str, list[float]], ylabel: str, log: bool = False) -> None:
    names = list(data)
    vals = [np.asarray(data[n])[np.isfinite(data[n])] for n in names]
    ax.boxplot(vals, showfliers=False)
    ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel(ylabel)
    if log:
        ax.set_yscale("log")
    ax.grid(alpha=0.3)


def figure_8_3(out: Path, tasks: list[dict[str, Any]]) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, env in zip(axes, ("training", "test"), strict=True):
        rows = _group(tasks, env)
        data = {
            label: [r["error"] for r in rows if r["method"] == m and (r["k"] > 0) == e]
            for (m, e), label in LABELS.items()
        }
        _boxes(ax, data, "t-error u(P, w*) / c*(w*)")
        ax.set_title(f"{env} (all users and k)")
    fig.tight_layout()
    fig.savefig(out / "figure-8-3.png", dpi=120)
    plt.close(fig)


def figure_per_k(out: Path, tasks: list[dict[str, Any]], ks: tuple[int, ...], env: str, name: str) -> None:
    sped = _group(_speedups([r for r in tasks if r["method"] == "learned"]), env)
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    keys = [(d.name, k) for d in DRIVERS for k in ks]
    _boxes(
        left,
        {f"{u} k={k}": [r["error"] for r in sped if r["user"] == u and r["k"] == k] for u, k in keys},
        "t-error of (E, w_hat)",
    )
    _boxes(
        right,
        {f"{u} k={k}": [r["speedup"] for r in sped if r["user"] == u and r["k"] == k] for u, k in keys},
        "planning speed-up over B",
        log=True,
    )
    fig.suptitle(f"{env}: t-error and planning speed-up by user and k")
    fig.tight_layout()
    fig.savefig(out / name, dpi=120)
    plt.close(fig)


def figure_8_2(out: Path, results: list[TrialResult], experiment: Any) -> None:
    first = {r.estimate["user"]: r for r in results if r.estimate["trial"] == 0}
    grid = experiment.training.grid
    fig, axes = plt.subplots(1, len(first), figsize=(3.6 * len(first) + 1.2, 4.0), layout="constrained")
    for ax, (user, res) in zip(np.atleast_1d(axes), first.items(), strict=True):
        ax.imshow(grid.cells > 50, origin="lower", cmap="Greys", extent=(0, grid.width_m, 0, grid.height_m), alpha=0.6)
        demo = res.demonstrations[0].poses
        ax.plot(demo[:, 1], demo[:, 2], "k--", lw=1, label="demonstration")
        for label, poses in res.paths.items():
            if poses.size and "(E" in label:
                sc = ax.scatter(
                    poses[:, 1],
                    poses[:, 2],
                    c=poses[:, 4],
                    cmap="coolwarm",
                    s=6,
                    vmin=0.5,
                    vmax=1.5,
                    label=label.split(" ", 1)[1],
                )
        ax.set_title(
            f"{user} ({res.estimate['w_hat'][0]:.2f}, {res.estimate['w_hat'][1]:.2f}, {res.estimate['w_hat'][2]:.2f})",
            fontsize=9,
        )
        ax.set_xlim(0, grid.width_m)
        ax.set_ylim(0, grid.height_m)
        ax.set_aspect("equal")
        ax.legend(fontsize=7, loc="lower right")
    fig.colorbar(sc, ax=axes, label="speed m/s (learned path)", shrink=0.8)
    fig.suptitle("Training task 1, trial 0: demonstration and the path planned with (E, w_hat), w_hat in brackets")
    fig.savefig(out / "figure-8-2.png", dpi=120)
    plt.close(fig)


def write_report(out: Path, results: list[TrialResult], info: dict[str, Any]) -> list[str]:
    setup, experiment = info["setup"], info["experiment"]
    tasks = [row for r in results for row in r.tasks]
    sets = [row for r in results for row in r.sets]
    estimates = [r.estimate for r in results]
    _write_csv(out / "tasks.csv", tasks)
    _write_csv(out / "sets.csv", sets)
    _write_csv(out / "estimates.csv", estimates)
    figure_8_2(out, results, experiment)
    figure_8_3(out, tasks)
    figure_per_k(out, tasks, setup.ks, "training", "figure-8-4.png")
    figure_per_k(out, tasks, setup.ks, "test", "figure-8-5.png")
    lib = experiment.library
    per_class = np.bincount(lib.connections.cls[lib.usable], minlength=lib.neighbourhood.n_classes)
    n_states = {
        e.name: experiment.builders[e.name].n_positions * lib.neighbourhood.states_per_position for e in experiment.envs
    }
    report = [
        "# Control sets learned from demonstrations: thesis 8.3 reproduced",
        "",
        f"Environments: 15 m x 15 m, lattice positions 1 m apart, 8 headings, 3 speeds (0.5, 1, 1.5 m/s): "
        f"15 x 15 x 8 x 3 = 5,400 states before obstacles ({', '.join(f'{k} {v:,}' for k, v in n_states.items())} "
        f"free). Neighbourhood x 1..4, y -3..3: {lib.connections.count // lib.neighbourhood.n_classes} connections "
        f"per start, of which {', '.join(map(str, per_class))} have a feasible trajectory. {setup.trials} trials x "
        f"{len(DRIVERS)} users, 3 demonstrations each, N = {setup.samples} prior samples, sigma = {setup.sigma}, "
        f"assumed {setup.sigma_hat}; k = {', '.join(map(str, setup.ks))} connections per start.",
        "",
        "## t-error of the learned and the naive control sets (Figure 8.3)",
        "",
        "Per task: `u(P, w*) / c*(w*)`, the user's cost of the path planned with the control set over the user's "
        "optimum on the full lattice `(B, w*)`; `(E, .)` pools every k.",
        "",
    ]
    overall_table(tasks, report)
    report += [
        "![Figure 8.3](figure-8-3.png)",
        "",
        "## By user and k: t-error and planning speed-up (Figures 8.4, 8.5)",
        "",
        "Speed-up: CPU time of a plan on `(B, w_hat)` over that on `(E, w_hat)`, the same task, the "
        "least of 3 plans each (the in-process planner: compiled bidirectional Dijkstra and the path's edges; the "
        "edge costs of the weight are computed once per lattice and not timed, as for a batch of plans).",
        "",
    ]
    per_k_table(tasks, setup.ks, report)
    report += [
        "![Figure 8.4](figure-8-4.png)",
        "",
        "![Figure 8.5](figure-8-5.png)",
        "",
        "## The MKSCS: MILP and heuristics",
        "",
        "`tau` is eq. 3.1 on the neighbourhood lattice (the t-error of the set itself, a worst case over its "
        "4,032 start-state pairs, not the task error above).",
        "",
    ]
    solver_table(sets, setup.ks, report)
    report += ["## The estimate w_hat (eq. 8.11)", ""]
    estimate_table(estimates, report)
    report += ["![Figure 8.2](figure-8-2.png)", ""]
    report += setup_notes(setup, int(lib.usable.sum()), ", ".join(map(str, per_class)))
    return report
