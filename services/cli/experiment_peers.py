"""``prefleet experiment peers``: every strategy under the peers' protocol on candidate files.

``--candidates FILE...`` runs on the given files (rewards or costs, read like ``prefleet learn``);
without it, two public-style sets are generated (seeded) into the output folder first: a
driving-style one (D = 4) and a manipulation-style one (D = 10), reward features with negative
values and near-duplicate candidates. The protocol is :mod:`shared.experiments.peers`; the report
(CSV, one PNG per file, markdown) has alignment and relative reward curves per strategy and beta,
the easiness of the queries and the targets checked at beta 5.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import matplotlib
import numpy as np
from tqdm import tqdm

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from services.cli.learn import COIN_FLIP, FORM_TEXT, read_source
from services.cli.reports import finish_report
from shared.errors import InvalidInput
from shared.experiments.peers import MERR_MODELS, PeerRun, public_style_set, run_peers
from shared.learning.probabilistic.candidates import CandidateFile, save_candidates
from shared.learning.probabilistic.guard import MIN_ACCURACY, check_min_accuracy

GENERATED = {"driving-style": (350, 4, 30000), "manipulation-style": (150, 10, 20000)}  # weights, D, cloud
THESIS = (
    "Thesis 7.4.2 (Driver, 4 reward features, unit-sphere users, its own beta): 84 % of Entropy's and 94 % of "
    "Regret's answers were right; Biyik et al. 2019 report 87 % for their strict queries."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("peers")
    g.add_argument("--candidates", type=Path, nargs="+", default=None, help="peers: candidate files (.npz)")
    g.add_argument("--betas", default="1,5,20", help="peers: Boltzmann scales of the users (comma list)")
    g.add_argument("--iterations", type=int, default=10, help="peers: queries per session")
    g.add_argument("--samples", type=int, default=1000, help="peers: prior weights added to each file's pool")
    g.add_argument("--sense", choices=("cost", "reward"), default=None, help="peers: features are costs or rewards")
    g.add_argument("--prior", choices=("sphere", "ball"), default="sphere", help="peers: the learners' prior")
    g.add_argument("--tolerance", type=float, default=1e-3, help="peers: equivalence tolerance (see learn)")
    g.add_argument(
        "--min-accuracy",
        type=float,
        default=MIN_ACCURACY,
        help="peers, probabilistic: answerability guard, the least posterior-predicted P(correct) of a query "
        "(default 0: off; 0.55 drops predicted coin flips)",
    )
    g.add_argument(
        "--merr-model",
        choices=MERR_MODELS,
        default="logistic",
        help="peers: MERR's user model, the users' Boltzmann beta averaged over each region (logistic, the "
        "protocol's: every learner is told the users' model), the thesis' constant p_hat 0.9 (accuracy), or both",
    )
    g.add_argument(
        "--regret-form",
        choices=("ratio", "reward-ratio", "difference"),
        default=None,
        help="peers: regret and path error form (default by the file's sense)",
    )


def generate_sets(out: Path, seed: int) -> list[Path]:
    paths = []
    for k, (name, (n, d, cloud)) in enumerate(GENERATED.items()):
        f, w = public_style_set(n, d, near_duplicates=20, rng=np.random.default_rng([seed, k]), cloud=cloud)
        path = out / f"{name}.npz"
        save_candidates(path, f, w, sense="reward", prior="sphere")
        paths.append(path)
    return paths


def run(args: argparse.Namespace) -> int:
    started = time.perf_counter()
    args.out.mkdir(parents=True, exist_ok=True)
    betas = tuple(float(b) for b in args.betas.split(",") if b.strip())
    if not betas or min(betas) <= 0 or args.trials < 1 or args.iterations < 1:
        raise InvalidInput("betas", "positive scales, at least one trial and one iteration", args.betas)
    check_min_accuracy(args.min_accuracy)
    paths = args.candidates or generate_sets(args.out, args.seed)
    runs: list[PeerRun] = []
    sources: dict[str, tuple[CandidateFile, str, str]] = {}
    for path in paths:
        source, form = read_source(args, path)
        sources[path.stem] = (source, form, describe_file(path, source))
        bar = lambda it, name=path.stem: tqdm(it, total=args.trials, desc=f"peers {name}", unit="trial")  # noqa: E731
        runs += run_peers(
            path.stem, source, form=form, betas=betas, trials=args.trials, iterations=args.iterations,
            samples=args.samples, seed=args.seed, progress=bar, min_accuracy=args.min_accuracy,
            merr_model=args.merr_model,
        )  # fmt: skip
    report = write_report(args.out, runs, sources, betas, args.min_accuracy)
    files = f" --candidates {' '.join(str(p) for p in args.candidates)}" if args.candidates else ""
    command = (
        f"prefleet experiment peers{files} --trials {args.trials} --betas {args.betas} --iterations "
        f"{args.iterations} --samples {args.samples} --prior {args.prior} --min-accuracy {args.min_accuracy:g} "
        f"{'' if args.merr_model == 'logistic' else f'--merr-model {args.merr_model} '}--seed {args.seed}"
    )
    finish_report(args.out, report, command, started)
    return 0


def describe_file(path: Path, source: CandidateFile) -> str:
    """The file's rows, how many were dropped as equivalent, the share of negative values and the sense."""
    with np.load(path) as doc:
        raw = np.asarray(doc["features" if "features" in doc.files else "feature_set"], dtype=np.float64)
    n = source.features.shape[0]
    return (
        f"{raw.shape[0]} rows in the file, {raw.shape[0] - n} dropped as equivalent to another (tolerance "
        f"{source.tolerance:g} of each feature's range); {np.mean(raw < 0):.0%} of the values are negative; "
        f"features are {source.sense}s"
    )


def curves(runs: list[PeerRun], attr: str) -> np.ndarray:
    return np.array([getattr(r.record, attr) for r in runs], dtype=np.float64)


def flips(runs: list[PeerRun]) -> float:
    pc = curves(runs, "p_correct")
    asked = pc[np.isfinite(pc)]
    return float(np.mean(asked < COIN_FLIP)) if asked.size else float("nan")


def write_report(
    out: Path,
    runs: list[PeerRun],
    sources: dict[str, tuple[CandidateFile, str, str]],
    betas: tuple[float, ...],
    min_accuracy: float = MIN_ACCURACY,
) -> list[str]:
    write_csv(out / "peers.csv", runs)
    strategies = list(dict.fromkeys(r.strategy for r in runs))
    trials = len({r.trial for r in runs})
    k = len(runs[0].record.alignment)
    at = sorted({0, min(4, k - 1), k - 1})
    report = [
        "# The peers' protocol: every strategy on public-style candidate sets",
        "",
        f"{trials} unit-sphere users per set, the same for every strategy and beta; {k} queries each; "
        "learners know beta and put a uniform prior on the unit sphere.",
        "",
        guard_text(min_accuracy),
        "",
    ]
    for name, (source, form, about) in sources.items():
        sel = [r for r in runs if r.candidates == name]
        n, d = source.features.shape
        report += [
            f"## {name}: {n} candidates, D = {d}",
            "",
            f"- {about}; regret and path error: {FORM_TEXT[form]}.",
            "",
            "| beta | strategy | alignment m at " + " / ".join(str(i + 1) for i in at) + " | relative reward at "
            + " / ".join(str(i + 1) for i in at) + f" | path error ({form}) at {k} | P(correct) | coin flips |",
            "|---|---|---|---|---|---|---|",
        ]  # fmt: skip
        for beta in betas:
            for s in strategies:
                cell = [r for r in sel if r.beta == beta and r.strategy == s]
                al, rr, pe = (curves(cell, a) for a in ("alignment", "relative_reward", "path_error"))
                report.append(
                    f"| {beta:g} | {s} | " + " / ".join(f"{al[:, i].mean():.3f}" for i in at) + " | "
                    + " / ".join(f"{rr[:, i].mean():.3f}" for i in at)
                    + f" | {pe[:, -1].mean():.3f} | {np.nanmean(curves(cell, 'p_correct')):.1%} | {flips(cell):.0%} |"
                )  # fmt: skip
        report += ["", *targets(sel, strategies, k), "", f"![{name}]({name}.png)", ""]
        plot(out / f"{name}.png", sel, strategies, betas, name)
    report += [f"- {THESIS}", "", *NOTES]
    return report


THESIS_MERR = ("merr (p_hat 0.9)", "merr (p_hat 0.9, uniform regions)")


def targets(sel: list[PeerRun], strategies: list[str], k: int) -> list[str]:
    """The three targets at beta 5 (or the beta nearest to it), each met or missed."""
    beta = min({r.beta for r in sel}, key=lambda b: abs(b - 5.0))

    def mean(s: str, attr: str) -> float:
        return float(curves([r for r in sel if r.beta == beta and r.strategy == s], attr)[:, -1].mean())

    lines = [f"Targets at beta {beta:g}, iteration {k}:", ""]
    if {"mvr", "random"} <= set(strategies):
        a, b = mean("mvr", "alignment"), mean("random", "alignment")
        lines.append(f"- mvr at least as aligned as random: {a:.3f} vs {b:.3f} ({'met' if a >= b else 'missed'})")
    if {"regret", "entropy"} <= set(strategies):
        a, b = mean("regret", "relative_reward"), mean("entropy", "relative_reward")
        ok = abs(a - b) <= 0.05
        lines.append(
            f"- regret within 0.05 of entropy in relative reward: {a:.3f} vs {b:.3f} ({'met' if ok else 'missed'})"
        )
    for m, u in (("merr", "merr (uniform regions)"), THESIS_MERR):  # volume and uniform region prior
        if {m, u} <= set(strategies):
            lines.append(
                f"- (measured, no target) {m}'s relative reward, volume vs uniform region prior: "
                f"{mean(m, 'relative_reward'):.3f} vs {mean(u, 'relative_reward'):.3f}"
            )
    shares = {s: flips([r for r in sel if r.beta == beta and r.strategy == s]) for s in strategies}
    over = [f"{s} {v:.0%}" for s, v in shares.items() if v > 0.10 and s not in THESIS_MERR]
    lines.append(
        "- no strategy of the protocol above 10 % coin-flip queries (P(correct) < 0.55): "
        + ("met" if not over else "missed by " + ", ".join(over))
    )
    if THESIS_MERR[0] in strategies:
        told = f" (told the users' beta: merr {shares['merr']:.0%})" if "merr" in shares else ""
        lines.append(
            "- (measured, no target) the thesis' constant-accuracy MERR, which the protocol does not run: coin flips "
            + ", ".join(f"{s} {shares[s]:.0%}" for s in THESIS_MERR if s in shares)
            + told
        )
    return lines


def guard_text(min_accuracy: float) -> str:
    if min_accuracy <= 0.5:
        return "Answerability guard: off (every pair the equivalence tolerance lets through may be asked)."
    return (
        f"Answerability guard: every strategy but random drops the pairs whose posterior-predicted accuracy "
        f"E_post[max(P, 1 - P)] is below {min_accuracy:g} (P the Boltzmann likelihood of the answer under its "
        "posterior; MVR, entropy and MERR with the users' beta; regret and MERR with p_hat with the beta at which a "
        "Boltzmann user is as accurate on a random question of the pool as their p_hat) and asks its best pair among "
        "the rest (its best pair when none is left)."
    )


def plot(path: Path, sel: list[PeerRun], strategies: list[str], betas: tuple[float, ...], name: str) -> None:
    fig, axes = plt.subplots(2, len(betas), figsize=(5 * len(betas), 7.5), squeeze=False)
    for col, beta in enumerate(betas):
        for i, s in enumerate(strategies):
            cell = [r for r in sel if r.beta == beta and r.strategy == s]
            for row, attr in enumerate(("alignment", "relative_reward")):
                a = curves(cell, attr)
                style = "--" if "uniform" in s else "-"
                axes[row, col].plot(np.arange(1, a.shape[1] + 1), a.mean(axis=0), style, color=f"C{i}", label=s)
        axes[0, col].set(title=f"beta = {beta:g}", ylabel="mean alignment m")
        axes[1, col].set(xlabel="iteration", ylabel="mean relative reward")
        for row in (0, 1):
            axes[row, col].grid(alpha=0.3)
    axes[0, -1].legend(fontsize=8)
    fig.suptitle(f"{name}: the peers' protocol")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_csv(path: Path, runs: list[PeerRun]) -> None:
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(
            ["candidates", "beta", "strategy", "trial", "iteration", "alignment", "relative_reward", "path_error",
             "weight_error", "p_correct"]
        )  # fmt: skip
        for r in runs:
            rec = r.record
            for i in range(len(rec.alignment)):
                w.writerow(
                    [r.candidates, r.beta, r.strategy, r.trial, i + 1, rec.alignment[i], rec.relative_reward[i],
                     rec.path_error[i], rec.weight_error[i], rec.p_correct[i]]
                )  # fmt: skip


NOTES = [
    "## How this set-up differs from the peers'",
    "",
    "- The sets are generated, not the peers' recorded trajectories: a cloud of trajectory features uniform in a "
    "shifted ellipsoid, each candidate the cloud's reward maximizer for a weight on the unit sphere (the thesis' "
    "look-up table, 7.4), plus 20 copies perturbed by 1e-6 of the features' spread (the near-duplicates numerical "
    "optimizers return). The loader drops those copies (tolerance); the strategies' guard would refuse them anyway.",
    "- The learners sample the unit sphere; the peers' samplers draw in the unit ball and normalize the samples. "
    "The sphere is the simulated users' own model.",
    "- MERR and regret weigh a pool of the file's weights plus 1000 prior draws (thesis Algorithms 5 and 6); MVR, "
    "entropy and random use 100 Metropolis-Hastings samples. regret-incremental starts from 8 prior draws and adds "
    "8 per query (thesis 10.3). MERR and regret-incremental keep the current path (Algorithm 5, eq. 10.1); the "
    "others choose both candidates, as published.",
    "- MERR (the rows merr and merr (uniform regions)) is told the users' beta, as MVR and entropy are: the users "
    "here are Boltzmann with a known beta, and the protocol gives every learner the users' model, so this is the "
    "same information, not a tuned setting. It is eq. 6.3 with the pair-dependent accuracy eq. 6.2 allows, "
    "p^ij = sigma(beta gap_ij(w)) averaged over each region's pool weights, and as query score the expected error of "
    "the region posterior instead of eq. 6.10's expected posterior measure, which under any pair-dependent accuracy "
    "is lowest for a near tie (shared/learning/probabilistic/merr_logistic.py).",
    "- Regret assumes the thesis' constant accuracy p_hat 0.85, as thesis 7.4 ran it on Driver; its likelihood does "
    "not see how hard a pair is to answer; only the answerability guard (when on) does, with the Boltzmann scale "
    "its p_hat implies on the pool.",
    "- The rows merr (p_hat 0.9) (--merr-model accuracy or both) are the thesis' chapter 6 MERR with its constant "
    "accuracy p_hat 0.9 (experiment 1), kept for comparison and not part of the protocol: they ignore the users' "
    "beta that the protocol gives every learner. Every row is seeded by its place in the full list, so each is the "
    "same whichever --merr-model runs it.",
    "- Why the constant-accuracy MERR asks coin flips: under the constant accuracy of eq. 6.2 every answer is equally "
    "informative whatever the pair's reward gap, so eq. 6.10 picks the pair that splits the regions' posterior most "
    "evenly, and near the user's optimum that pair is often one the user can hardly tell apart (thesis 6.4 names "
    "this limitation of the model). Such pairs differ by far more than the equivalence tolerance: they are hard for "
    "this user, not near-duplicates. At beta 1 every strategy's share is high because the users themselves are noisy.",
    "- The answerability guard cannot close that gap: it predicts a pair's accuracy as a posterior mean, and while "
    "MERR's posterior is broad a pair the user can hardly tell apart still has a large gap under most posterior "
    "weights (MERR's coin-flip queries are predicted at about 0.6-0.8). MVR's and entropy's own scores already avoid "
    "pairs they predict to be coin flips, so the guard changes none of their queries.",
]
