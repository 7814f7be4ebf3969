"""Tables, CSV files and figures of ``prefleet experiment probabilistic``, with the thesis' numbers beside ours."""

from __future__ import annotations

import csv
from collections import Counter
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from shared.lattice.graph import MotionGraph
from shared.learning.probabilistic import merr

THESIS_6 = {
    "1": "MERR: 70 % of trials pass 0.5 within 30 iterations, median passes 0.5 at iteration 17 and 0.9 at 21; "
    "MVR: 40 %, median below 0.2 after 30.",
    "2": "p = 0.9: MERR 80 % (median 0.6), MVR under 45 % reach 0.5; p = 0.8: MERR 42 %, MVR 20 %.",
    "3": "A misestimate of +-0.1 changes little; p = 0.7 learns slowly, on the 52-constraint spec hardly at all.",
}
THESIS_7 = (
    "Mobile (Fig. 7.3c): weight error no better for either; Regret reaches near-zero path error for nearly all "
    "trials after 5 iterations, Entropy's median is 0 at iteration 8 with a mean of about 0.15. Both users answer "
    "99 % correctly (Fig. 7.4)."
)


def _posteriors(rows: list[dict[str, Any]]) -> np.ndarray:
    return np.array([r["rec"].user_region_posterior for r in rows])


def _first_at(curve: np.ndarray, level: float) -> str:
    hit = np.nonzero(curve >= level)[0]
    return str(int(hit[0]) + 1) if hit.size else "never"


def chapter_6_table(rows: list[dict[str, Any]], report: list[str]) -> None:
    report += [
        "| experiment | cell | trials | final >= 0.5 | reached 0.5 | final >= 0.9 | median at 10 / 20 / last "
        "| median passes 0.5 / 0.9 |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for exp in (1, 2, 3):
        cells = list(dict.fromkeys(r["cell"] for r in rows if r["experiment"] == exp))
        for cell in cells:
            a = _posteriors([r for r in rows if r["experiment"] == exp and r["cell"] == cell])
            med = np.median(a, axis=0)
            report.append(
                f"| {exp} | {cell} | {a.shape[0]} | {np.mean(a[:, -1] >= 0.5):.0%} "
                f"| {np.mean(a.max(axis=1) >= 0.5):.0%} | {np.mean(a[:, -1] >= 0.9):.0%} "
                f"| {med[9]:.2f} / {med[min(19, med.size - 1)]:.2f} / {med[-1]:.2f} "
                f"| {_first_at(med, 0.5)} / {_first_at(med, 0.9)} |"
            )
    one = {c: _posteriors([r for r in rows if r["experiment"] == 1 and r["cell"] == c]) for c in ("MERR", "MVR")}
    if all(v.size for v in one.values()):
        m_rate, v_rate = (float(np.mean(one[c][:, -1] >= 0.5)) for c in ("MERR", "MVR"))
        m_seen, v_seen = (float(np.mean(one[c].max(axis=1) >= 0.5)) for c in ("MERR", "MVR"))
        report += [
            "",
            f"Target (experiment 1, the user's region reaching posterior 0.5 within 30 answers, as the thesis "
            f"counts in 6.3.1): MERR >= 70 %, MVR <= 40 %; here MERR {m_seen:.0%} "
            f"({'met' if m_seen >= 0.7 else 'missed'}), MVR {v_seen:.0%} ({'met' if v_seen <= 0.4 else 'missed'}). "
            f"Still at or above 0.5 after the 30th answer: MERR {m_rate:.0%}, MVR {v_rate:.0%} (in the thesis every "
            f"trial that passed 0.5 stayed above it; here some fall back, see below). Already at "
            f"0.5 after the first answer (the user's region holds much of the prior volume): MERR "
            f"{np.mean(one['MERR'][:, 0] >= 0.5):.0%}, MVR {np.mean(one['MVR'][:, 0] >= 0.5):.0%}.",
        ]
        later = {c: v[v[:, 0] < 0.5] for c, v in one.items()}  # the trials a query has to move
        if all(v.size for v in later.values()):
            report.append("")
            report.append(
                "Of the trials below 0.5 after the first answer, reaching 0.5 within 30 answers: MERR "
                + ", MVR ".join(
                    f"{np.mean(later[c].max(axis=1) >= 0.5):.0%} of {later[c].shape[0]} (median posterior after "
                    f"the last answer {np.median(later[c][:, -1]):.2f})"
                    for c in ("MERR", "MVR")
                )
                + "."
            )
    report += [
        "",
        "'final' is the posterior of the user's region after the last answer, 'reached' at any answer up to it.",
        "",
        *(f"- Thesis, experiment {k}: {v}" for k, v in THESIS_6.items()),
        "",
    ]


def chapter_6_figures(out: Path, rows: list[dict[str, Any]]) -> None:
    for exp, title in ((1, "Experiment 1: MVR (Boltzmann) user"), (2, "Experiment 2: constant-accuracy user")):
        fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
        cells = list(dict.fromkeys(r["cell"] for r in rows if r["experiment"] == exp))
        levels = np.linspace(0, 1, 101)
        for cell in cells:
            a = _posteriors([r for r in rows if r["experiment"] == exp and r["cell"] == cell])
            left.plot(levels, [np.mean(a[:, -1] >= x) * 100 for x in levels], label=cell)
            right.plot(np.arange(1, a.shape[1] + 1), np.median(a, axis=0), label=cell)
        left.set(xlabel="posterior of the user's region", ylabel="% of trials reaching it (30 iterations)")
        right.set(xlabel="iteration", ylabel="median posterior of the user's region", ylim=(0, 1))
        for ax in (left, right):
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        fig.suptitle(f"{title} (thesis Fig. 6.{exp})")
        fig.tight_layout()
        fig.savefig(out / f"figure-6-{exp}.png", dpi=110)
        plt.close(fig)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharey=True)
    for ax, (spec, p) in zip(axes.flat, [(26, 0.7), (26, 0.85), (52, 0.7), (52, 0.85)], strict=True):
        for r_cell in dict.fromkeys(r["cell"] for r in rows if r["experiment"] == 3 and r["spec"] == spec):
            if f"p={p} " not in r_cell:
                continue
            a = _posteriors([r for r in rows if r["experiment"] == 3 and r["cell"] == r_cell])
            ax.plot(np.arange(1, a.shape[1] + 1), a.mean(axis=0), label=r_cell.split(" ", 2)[2])
        ax.set(title=f"{spec} areas, p = {p}", xlabel="iteration", ylabel="mean posterior of the user's region")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Experiment 3: MERR with a misestimated accuracy (thesis Fig. 6.3)")
    fig.tight_layout()
    fig.savefig(out / "figure-6-3.png", dpi=110)
    plt.close(fig)


def _boxes(ax: Any, data: dict[str, np.ndarray], ylabel: str) -> None:
    names = list(data)
    k = next(iter(data.values())).shape[1]
    width = 0.8 / len(names)
    for i, name in enumerate(names):
        pos = np.arange(1, k + 1) + (i - (len(names) - 1) / 2) * width
        b = ax.boxplot(
            data[name], positions=pos, widths=width * 0.9, showmeans=True, patch_artist=True, manage_ticks=False
        )
        for patch in b["boxes"]:
            patch.set_facecolor(f"C{i}")
            patch.set_alpha(0.5)
        ax.plot([], [], color=f"C{i}", label=name, linewidth=6, alpha=0.5)
    ax.set(xlabel="iteration", ylabel=ylabel, xticks=range(1, k + 1))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def chapter_7(out: Path, ch7: dict[str, Any], report: list[str]) -> None:
    mob = ch7["mobile"]
    by = {s: [m["rec"] for m in mob if m["strategy"] == s] for s in ("Regret", "Entropy")}
    we = {s: np.array([r.weight_error for r in v]) for s, v in by.items()}
    pe = {s: np.array([r.path_error for r in v]) for s, v in by.items()}
    pc = {s: np.array([r.p_correct for r in v]) for s, v in by.items()}
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4))
    _boxes(a, we, "weight error (eq. 7.3)")
    _boxes(b, pe, "path error (eq. 7.4)")
    fig.suptitle("Mobile: Regret vs Entropy (thesis Fig. 7.3c)")
    fig.tight_layout()
    fig.savefig(out / "figure-7-3.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 4))
    _boxes(ax, pc, "P(correct answer) (eq. 7.14)")
    fig.suptitle("Easiness of queries (thesis Fig. 7.4)")
    fig.tight_layout()
    fig.savefig(out / "figure-7-4.png", dpi=110)
    plt.close(fig)
    s = ch7["setup"]
    report += [
        f"## Chapter 7, *Mobile*: {len(s.tasks)} tasks, {s.planner.dim} areas ({s.coverage:.0%} of the free space), "
        f"{s.planner.dim + 1} weights; {len(by['Regret'])} trials per strategy; Boltzmann beta = {ch7['beta']:.3g}",
        "",
        f"Candidates per task (pre-sampled from {len(s.pools[0].weights)} weights): "
        + ", ".join(str(p.n) for p in s.pools)
        + " (thesis: 5-32).",
        "",
        "| strategy | path error mean / median at 1, 5, 8, 10 | share of trials at 0 (iteration 5 / 10) "
        "| weight error mean at 10 | P(correct) |",
        "|---|---|---|---|---|",
    ]
    for name in by:
        e = pe[name]
        cols = " · ".join(f"{e[:, i].mean():.3f} / {np.median(e[:, i]):.3f}" for i in (0, 4, 7, 9))
        report.append(
            f"| {name} | {cols} | {np.mean(e[:, 4] < 1e-9):.0%} / {np.mean(e[:, 9] < 1e-9):.0%} "
            f"| {we[name][:, -1].mean():.3f} | {np.nanmean(pc[name]):.1%} |"
        )
    report += [
        "",
        f"- Thesis: {THESIS_7}",
        "",
        "![Figure 7.3](figure-7-3.png)",
        "",
        "![Figure 7.4](figure-7-4.png)",
        "",
    ]
    sample_free(out, ch7["sample_free"], report)
    generalization(out, ch7["generalization"], report)
    with (out / "mobile.csv").open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["strategy", "trial", "iteration", "weight_error", "path_error", "p_correct"])
        for m in mob:
            r = m["rec"]
            for k in range(len(r.path_error)):
                w.writerow([m["strategy"], m["trial"], k + 1, r.weight_error[k], r.path_error[k], r.p_correct[k]])


def sample_free(out: Path, rows: list[dict[str, Any]], report: list[str]) -> None:
    report += [
        "## Thesis 10.3: sample-free regret vs pre-sampled regret",
        "",
        "| variant | shortest-path calls for 10 queries | path error mean at 1 / 5 / 10 | share at 0 after 10 |",
        "|---|---|---|---|",
    ]
    fig, ax = plt.subplots(figsize=(7, 4))
    for i, label in enumerate(dict.fromkeys(r["variant"] for r in rows)):
        sel = [r for r in rows if r["variant"] == label]
        e = np.array([r["rec"].path_error for r in sel])
        calls = np.array([[r["upfront"] + c for c in r["rec"].calls] for r in sel]).mean(axis=0)
        ax.plot(calls, e.mean(axis=0), "o-", color=f"C{i}", label=label)
        report.append(
            f"| {label} | {calls[-1]:.0f} | {e[:, 0].mean():.3f} / {e[:, 4].mean():.3f} / {e[:, 9].mean():.3f} "
            f"| {np.mean(e[:, -1] < 1e-9):.0%} |"
        )
    ax.set(xlabel="shortest-path calls (pre-sampling included)", ylabel="mean path error", xscale="log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle("Sample-free vs pre-sampled regret (10 queries)")
    fig.tight_layout()
    fig.savefig(out / "figure-10-3.png", dpi=110)
    plt.close(fig)
    report += ["", "The thesis proposes this method without results (10.3).", "", "![Figure 10.3](figure-10-3.png)", ""]


def generalization(out: Path, g: dict[str, list[float]], report: list[str]) -> None:
    train, weight, test = (np.array(g[k]) for k in ("train_path", "weight", "test_path"))
    r_path = float(np.corrcoef(train, test)[0, 1]) if train.std() > 0 and test.std() > 0 else float("nan")
    r_weight = float(np.corrcoef(weight, test)[0, 1]) if weight.std() > 0 and test.std() > 0 else float("nan")
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    a.scatter(train, test, s=6, alpha=0.4)
    a.set(xlabel="training path error", ylabel="test path error (held-out tasks)", title=f"Pearson r = {r_path:.2f}")
    b.scatter(weight, test, s=6, alpha=0.4, color="C1")
    b.set(xlabel="weight error", title=f"Pearson r = {r_weight:.2f}")
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.suptitle("Generalization of the error (thesis Fig. 7.5)")
    fig.tight_layout()
    fig.savefig(out / "figure-7-5.png", dpi=110)
    plt.close(fig)
    report += [
        "## 7.4.3: generalization of the error",
        "",
        f"{train.size} estimates (perturbed user weights) on the Mobile specification; "
        "task 1 trains, the other two test.",
        "",
        "| training error | Pearson r with the test path error | thesis (Driver / Extended / Mobile) |",
        "|---|---|---|",
        f"| path error | {r_path:.2f} | 0.92 / 0.80 / no correlation |",
        f"| weight error | {r_weight:.2f} | 0.28 / 0.28 / no correlation |",
        "",
        "![Figure 7.5](figure-7-5.png)",
        "",
    ]


def write_report(out: Path, graph: MotionGraph, ch6: dict[str, Any], ch7: dict[str, Any]) -> list[str]:
    report = [
        "# Probabilistic learners: thesis chapters 6, 7 and 10.3 reproduced",
        "",
        f"Graph: the bundled warehouse as a 4-connected 0.5 m roadmap, {graph.n_states:,} states, "
        f"{graph.n_edges:,} edges, parallel edges at 0.5 and 1 m/s (the thesis' chapter 6 grid has 5,185 vertices).",
        "",
        "## Chapter 6: MERR vs MVR",
        "",
    ]
    for n, s in ch6["setups"].items():
        kinds = Counter(r.kind.value.replace("_", " ") for r in s.spec.rules)
        made = ", ".join(f"{v} {k}s" for k, v in kinds.items())
        report.append(
            f"- {s.planner.dim} constraints ({len(s.spec.rules)} rules: {made}) covering {s.coverage:.0%} of the "
            "free space (thesis: 26 constraints 33 %, 41 constraints 40 %, 52 constraints 73 %); tasks "
            + ", ".join(
                f"{t.task_id} ({p.n} candidates, {len(merr.exact_regions(p))} of them regions no draw hit)"
                for t, p in zip(s.tasks, s.pools, strict=True)
            )
            + f" from {len(s.pools[0].weights)} pre-sampled weights each; penalties in [0, {s.upper[0]:.2f}] s per "
            f"edge; MVR users' beta = {ch6['betas'][n]:.3g}."
        )
    report += ["", f"Users' paths that no pre-sampled weight found: {ch6['missed']} of {ch6['users']}.", ""]
    chapter_6_table(ch6["rows"], report)
    chapter_6_figures(out, ch6["rows"])
    report += [
        "![Figure 6.1](figure-6-1.png)",
        "",
        "![Figure 6.2](figure-6-2.png)",
        "",
        "![Figure 6.3](figure-6-3.png)",
        "",
    ]
    with (out / "chapter-6.csv").open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["experiment", "cell", "spec", "task", "user", "rep", "iteration", "user_region_posterior"])
        for r in ch6["rows"]:
            for k, v in enumerate(r["rec"].user_region_posterior):
                w.writerow([r["experiment"], r["cell"], r["spec"], r["task"], r["user"], r["rep"], k + 1, v])
    chapter_7(out, ch7, report)
    report += [*SETUP_NOTES, "", *DIFFERENCES, ""]
    return report


SETUP_NOTES = [
    "## How this set-up differs from the thesis'",
    "",
    "- Specifications are designed along the set-up's tasks, as the thesis' users drew theirs where the tasks "
    "pass (`shared/experiments/corridors.py`): chapter 6's 26, 41 and 52 constraints are one-way roads (two "
    "constraints each, thesis 6.3 footnote), avoid zones and 0.5 m/s speed zones in the study's median "
    "proportions 13 : 5 : 7, each across one of the two tasks' fastest paths from wall to wall (at most 3 m "
    "to either side); Mobile's 18 areas are avoid zones across the three tasks' paths. The thesis' chapter 6 "
    "specifications were drawn by users on an industrial layout, so their coverage differs from ours "
    "(above).",
    "- Features: chapter 6 counts the edges in each constraint (6.2.1); Mobile measures the metres driven in "
    "each area (7.4: 'the length of path P in the i-th constraint'), so its weights are seconds per metre.",
    "- Tasks: the site's longest tasks, no two between the same points (two in chapter 6, three in Mobile).",
    "- Bounds: chapter 6's penalties lie in [0, 0.05 w_max] s per edge, w_max the largest Lemma 2 bound "
    "t(P_inf) of the tasks, rewards in [l_i, 0] (5.2.2), time weight 1. The thesis gives no value for its "
    "w_max; with Lemma 2's own (a single violating edge may cost a whole path's time) a trial run had pools of "
    "5-10 candidates and every user's path in the initial path's region (60-98 % of the volume), whereas the "
    "thesis' users' paths often differ from the initial one (6.3.1). 0.05 is Table 4.3's middle lambda.",
    "- Regions (chapter 6) are the paths of 1000 pre-sampled weights per task, the initial path and the "
    "users' paths (the thesis' O holds every region, so the user's too). A region with pre-sampled weights is "
    "decided on them; one no draw hit is decided exactly by LPs (`shared/learning/probabilistic/merr.py`: "
    "an interior point, min and max of h.w over the region for each answer) with the volume share "
    "1/(M + 2) instead of being dropped.",
    "- MERR's region prior is each region's share of the pre-sampled weights (its volume under the uniform "
    'weight prior); the thesis\' uniform prior over regions runs beside it as "MERR, uniform regions". MERR '
    "starts from the path of w0 (every penalty at its bound, every road reward at its largest, 5.2.2).",
    "- MVR is Sadigh et al. 2017's volume removal: its user model min(1, exp(-beta (c_i - c_j))) scores the queries "
    "and samples the posterior, with the current path kept as the thesis ran it; the simulated users of "
    "experiment 1 answer by the logistic model. MVR's posterior of the user's region is the share of its "
    "Metropolis-Hastings samples whose optimal candidate is the user's path; MVR and Entropy use 100 samples.",
    "- Candidates within 1e-3 of each feature's range are one candidate (the scale-aware tolerance); no query asks "
    "about two of them.",
    "- The Boltzmann scale beta is set so that a median candidate pair is answered right with probability 0.9 "
    "in chapter 6 (the thesis tuned it by hand to about 0.9) and 0.99 in Mobile (the thesis measured 99 %).",
    "- Chapter 7 weights, time included, lie on the positive unit sphere (the planner needs non-negative costs); "
    "the thesis sampled the whole sphere for Driver.",
    "- Entropy chooses among all pairs of the same pre-sampled candidates as Regret (as the thesis did for Mobile).",
]

DIFFERENCES = [
    "## Why our numbers differ from the thesis'",
    "",
    "- Chapter 6, MVR: its successes are the trials whose user's region holds much of the prior volume (the "
    "'already at 0.5 after the first answer' share above); elsewhere its volume-removal queries hardly move "
    "the posterior of the user's region, as in the thesis, where its median stays below 0.2 (the trials below "
    "0.5 after the first answer, above).",
    "- Chapter 6, MERR, experiment 1: more trials pass 0.5 at some answer than end above it. The users of "
    "experiment 1 answer by the logistic model of Sadigh et al., right with probability near 1/2 on a pair "
    "of nearly equal cost, whereas MERR assumes a fixed p_hat; a run of such answers moves the mass to a "
    "neighbouring region. The thesis saw no trial fall back. With a fixed accuracy (experiment 2) final "
    "and passing shares nearly agree.",
    "- Chapter 6, experiments 2 and 3 learn better than the thesis' (p = 0.8, and p = 0.7 on 52 constraints): "
    "our specifications lie along only two tasks' corridors (a third of the free space, the thesis' 52 "
    "covered 73 %), so 52 constraints give pools no larger than 26 do, and the volume prior starts the "
    "user's region high when it is a large one. The thesis' uniform region prior learns less here too.",
    "- LP-decided regions: every user's path and every candidate was found by some pre-sampled weight in "
    "this run, so no region needed the LPs; they act when a pool misses one (tested in "
    "`tests/shared/learning/probabilistic/test_merr.py`).",
    "- Mobile: the pools hold few paths (thesis 5-32). The three longest tasks cross open floor, where a "
    "zone reaching at most 3 m across leaves paths beside it, and a 4-connected roadmap has many paths of "
    "the fastest time; metres inside a zone weigh little against a detour's seconds, so most weights of the "
    "sphere pick the same path. With so few candidates both strategies reach path error 0 in a few answers "
    "(the thesis' Entropy kept a mean of 0.15 at iteration 8), the 10.3 variants tie, and P(correct) stays "
    "below the calibrated 0.99, presumably because the queries pick pairs closer in cost than the median pair.",
]
