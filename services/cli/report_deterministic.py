"""Tables, CSV files and figures of ``prefleet experiment deterministic``, with the thesis' numbers beside ours."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from shared.experiments.deterministic import MultiTaskResult, Trial, carried

J = 30  # the thesis' budget of user iterations (4.3)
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
THESIS_5 = (  # thesis 5.4.3, the 31 participants' means: task time ratio, reduction (task, global) in %,
    "| thesis (31 participants) | 31 | 1.81 -> 1.55 (14.4 %) | | (11.8 %) | 0.881 -> 0.914 | 0.44 / 0.62 | |"
)  # entropy ratio, alpha_all / alpha_tasks


def _slug(name: str) -> str:
    return name.replace(", ", "-").replace(" ", "-")


def table_4_3(out: Path, name: str, pairs: list[dict[str, Any]], report: list[str]) -> None:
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
        p0 = np.mean([t.error0 <= 1e-9 for t in trials]) * 100
        rows.append((n, lam, len(trials), it, i10, dc, sp, tm, p0, *thesis))
    with (out / f"{_slug(name)}-table-4-3.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                *("n", "lambda", "trials", "I", "I10", "dC_percent", "shortest_paths", "t_mean_ms"),
                *("p0_optimal_percent", "thesis_I", "thesis_I10", "thesis_dC", "thesis_A_star", "thesis_t_mean_s"),
            ]
        )
        w.writerows(rows)
    inside = sum(4 <= r[3] <= 12 and 8 <= r[5] <= 38 for r in rows)
    beaten = np.mean([p["minSearch"].improvement > 1e-9 for p in pairs]) if pairs else 0.0
    report += [
        "### Table 4.3 (pi_minSearch; ours / thesis)",
        "",
        "| n | lambda | trials | I | I10% | Delta C [%] | shortest paths | t_mean | P0 optimal |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for n, lam, k, it, i10, dc, sp, tm, p0, ti, ti10, tdc, tsp, ttm in rows:
        report.append(
            f"| {n} | {lam} | {k} | {it:.1f} / {ti} | {i10:.1f} / {ti10} | {dc:.1f} / {tdc} | {sp:.0f} / {tsp} "
            f"| {tm:.1f} ms / {ttm} s | {p0:.0f} % |"
        )
    report += [
        "",
        f"Cells with I in 4-12 and Delta C in the thesis' 8-38 % band: {inside} of {len(rows)}. "
        f"The final path beats P0 in {beaten:.1%} of the trials (thesis: 57.4 %).",
        "",
    ]


def table_4_2(out: Path, name: str, pairs: list[dict[str, Any]], report: list[str]) -> None:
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
    with (out / f"{_slug(name)}-table-4-2.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["row", *[f"j{j + 1}" for j in range(9)]])
        for k, values in pct.items():
            w.writerow([k, *[f"{x:.1f}" for x in values]])
            w.writerow([f"thesis {k}", *THESIS_4_2[k]])
    report += [
        f"### Table 4.2 (% of the {len(pairs)} trials with the lower c(P_best) at iteration j; ours / thesis)",
        "",
        "| iteration | " + " | ".join(str(j + 1) for j in range(9)) + " |",
        "|---" * 10 + "|",
    ]
    for k, values in pct.items():
        cells = " | ".join(f"{o:.0f} / {t}" for o, t in zip(values, THESIS_4_2[k], strict=True))
        report.append(f"| {k} | {cells} |")
    report.append("")


def figure_4_6(out: Path, name: str, curves: dict[tuple[str, str], list[list[float]]], report: list[str]) -> None:
    path = out / f"{_slug(name)}-figure-4-6.png"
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
    trials = len(next(iter(curves.values()))) if curves else 0
    report += [
        f"### Figure 4.6: `{path.name}` ({trials} trials per user type)",
        "",
        "| user | policy | error of P_best at j=1 | at j=30 |",
        "|---|---|---|---|",
    ]
    for (kind, policy), v in curves.items():
        report.append(
            f"| {kind} | {policy} | {np.mean([r[0] for r in v]):.3f} | {np.mean([r[J - 1] for r in v]):.3f} |"
        )
    report += [
        "",
        "Thesis: the low-trust user gains most (its optimum beats P0 by over 80 %), the high-trust user's P0 is "
        "mostly optimal already; both policies converge after five to eight iterations.",
        "",
    ]


def chapter_5(out: Path, name: str, results: list[tuple[str, MultiTaskResult]], report: list[str]) -> None:
    with (out / f"{_slug(name)}-chapter-5.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                *("user", "iterations", "task_time_ratio_initial", "task_time_ratio_final", "task_time_ratio_kept"),
                *("global_time_ratio_initial", "global_time_ratio_final", "entropy_ratio_initial"),
                *("entropy_ratio_final", "improvement_percent", "alpha_all", "alpha_tasks"),
            ]
        )
        for kind, r in results:
            w.writerow(
                [
                    *(kind, r.iterations, *r.task_time_ratio, r.task_time_ratio_kept, *r.global_time_ratio),
                    *(*r.entropy_ratio, r.improvement, r.accepted, r.accepted_tasks),
                ]
            )

    def block(label: str, rs: list[MultiTaskResult]) -> list[str]:
        m = np.array([[*r.task_time_ratio, r.task_time_ratio_kept, *r.global_time_ratio, *r.entropy_ratio] for r in rs])
        mean = m.mean(axis=0)
        task_drop, global_drop = 100 * (1 - mean[1] / mean[0]), 100 * (1 - mean[4] / mean[3])
        return [
            f"| {label} | {len(rs)} | {mean[0]:.2f} -> {mean[1]:.2f} ({task_drop:.1f} %) "
            f"| {100 * (1 - mean[2] / mean[0]):.1f} % | {mean[3]:.2f} -> {mean[4]:.2f} ({global_drop:.1f} %) "
            f"| {mean[5]:.3f} -> {mean[6]:.3f} | {np.mean([r.accepted for r in rs]):.2f} "
            f"/ {np.mean([r.accepted_tasks for r in rs]):.2f} | {np.mean([r.improvement for r in rs]):.1f} % |"
        ]

    report += [
        "### Chapter 5: multi-task sessions (10 tasks, 20 iterations, Algorithm 4 with |L'| = 5)",
        "",
        "| users | sessions | task time ratio w0 -> w_final (reduction) | reduction, rewards kept "
        "| global time ratio | entropy ratio | alpha_all / alpha_tasks | cost improvement |",
        "|---|---|---|---|---|---|---|---|",
        *block("all", [r for _, r in results]),
    ]
    for kind in dict.fromkeys(k for k, _ in results):
        report += block(kind, [r for k, r in results if k == kind])
    report += [THESIS_5, ""]


DIFFERENCES = [
    "## Why our numbers differ from the thesis'",
    "",
    "- Table 4.3, I: every designed rule crosses the trial task's fastest path, so each of the n constraints "
    "bounds some candidate path and minSearch has more weights to settle; I grows with n faster than the "
    "thesis' (11 at n = 20), where 'additional constraints are not always relevant' (4.3). The sites' own "
    "rules nearest the task, not all on its path, grow I more slowly.",
    "- Table 4.3, Delta C: mostly in the band for lambda = 0.005, below it for 0.05 and 0.5, where the 'P0 "
    "optimal' column shows how often P0 (every rule obeyed) is already the user's optimum (Delta C = 0). A "
    "violation counts every edge inside the rule (4.2.1); a designed rule is 1.5-16 m long along the path, "
    "3-46 edges of 0.5 or 0.35 m, so at lambda w_max per edge crossing it costs more than most detours save. "
    "The thesis' 8-15 % at lambda = 0.5 means its violations spanned fewer edges or its detours were longer; "
    "it does not give its constraints' sizes. The same makes the final path beat P0 in fewer trials than the "
    "thesis' 57.4 %.",
    "- I10%: ours reach the 10 % approximation within a few answers where the thesis needed 8-9 at "
    "lambda = 0.05: detours around our rules are short (the warehouse's parallel aisles, the depot's open "
    "floor), so P0 is within 10 % of the optimum in most trials (Figure 4.6's error of P_best at j = 1).",
    "- Shortest paths: ours include the Lemma 2 and optimum plans of each trial and grow with I; t_mean is "
    "this implementation's Dijkstra on a few thousand vertices (ms), not comparable with the thesis' seconds.",
    "- Table 4.2: ties are more frequent at iterations 2-4 (P0 often optimal) and less frequent at 6-9 "
    "(our trials run longer, so the policies still differ). The thesis' minSearch led at iterations 2-8; "
    "here the lead is smaller and not always minSearch's (see each site's table).",
    "- Figure 4.6: the thesis' low-trust user's optimum beats P0 by over 80 %, ours by a few percent: a "
    "designed rule is redrawn when it leaves a task no violation-free path (Lemma 2), and on these sites that "
    "path is only slightly longer. Moderate and high-trust users' P0 is (nearly) always optimal, as the "
    "thesis' high-trust one's.",
    "- Chapter 5: the study's people preferred the new path in 44 % of answers (alpha_all); our simulated "
    "participants far less, a third of them (high-trust) hardly ever, so the time ratio falls mostly in the "
    "low-trust participants' sessions. Part of the fall comes from w_final = argmax 1.w dropping every "
    "reward no answer holds (compare 'rewards kept'). The initial entropy ratio is lower than the thesis' "
    "because 21 rules along ten tasks' corridors, or the sites' own lanes, pull the paths onto the same edges.",
]
