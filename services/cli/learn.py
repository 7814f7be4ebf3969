"""``prefleet learn --candidates FILE``: simulated probabilistic learning sessions on a finite candidate set.

The file is an ``.npz`` with ``features`` (N x D; ``feature_set`` also read), optionally
``weights`` (N x D, the weight each candidate is optimal for), ``lower``/``upper`` (D,, the box
prior, default [0, 1]^D), ``sense`` (``cost`` or ``reward``) and ``prior`` (``box``, ``ball`` or
``sphere``); ``--sense`` and ``--prior`` override the file. Each trial takes a hidden user weight
(``--users``: drawn from the prior, the file's ``weights`` in turn, or a list in a ``.npy`` or
text file) and answers ``--iterations`` queries. The command prints, per strategy and
iteration, the weight error (eq. 7.3) and alignment m, the path error (eq. 7.4 in the regret
form), the relative reward, the share of correct answers and of coin-flip queries, and writes
``sessions.csv`` and ``errors.png`` to ``--out``.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from tqdm import tqdm

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from shared.errors import FormatError, InvalidInput
from shared.experiments.probabilistic import FileOracle, SessionRecord, simulate
from shared.learning.probabilistic.candidates import SENSES, TOLERANCE, CandidateFile, load_candidates
from shared.learning.probabilistic.guard import MIN_ACCURACY
from shared.learning.probabilistic.learners import MODELS_OF, STRATEGIES, LearnerConfig
from shared.learning.probabilistic.merr import REGION_PRIORS
from shared.learning.probabilistic.priors import PRIORS
from shared.learning.probabilistic.users import USER_MODELS, HiddenWeights, SimulatedUser
from shared.planning.accuracy import ERROR_FORMS

COIN_FLIP = 0.55  # a query whose right answer comes with P < 0.55 is a coin flip
FORM_TEXT = {
    "ratio": "ratio c / c* (eqs. 7.4, 7.7; costs positive)",
    "reward-ratio": "reward ratio 1 - R / R* (thesis 7.4; optimal rewards positive)",
    "difference": "difference c - c* = R* - R (any sign)",
}


def add_candidate_arguments(p: argparse.ArgumentParser) -> None:
    """The options that say how to read a candidate file (``learn`` and ``experiment peers``)."""
    p.add_argument("--sense", choices=SENSES, default=None, help="features are costs or rewards (default: the file's)")
    p.add_argument("--prior", choices=PRIORS, default=None, help="the weight prior (default: the file's, else box)")
    p.add_argument(
        "--tolerance",
        type=float,
        default=TOLERANCE,
        help="candidates within this share of each feature's range "
        "are equivalent and never asked about together (default 1e-3; 0: exact)",
    )
    p.add_argument(
        "--regret-form",
        choices=ERROR_FORMS,
        default=None,
        help="regret and path error: ratio (costs), reward-ratio or difference (default: ratio for costs, "
        "difference for rewards)",
    )


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("learn", help=help_text)
    p.add_argument("--candidates", type=Path, required=True, help=".npz with features (N x D) [, weights]")
    p.add_argument("--strategy", default="regret", help="one or more of " + ", ".join(STRATEGIES) + " (comma list)")
    p.add_argument("--user", default="boltzmann", choices=USER_MODELS, help="the simulated user model")
    p.add_argument("--users", default="prior", help="hidden weights: prior, file (its weights) or a .npy/.txt list")
    p.add_argument("--beta", type=float, default=1.0, help="Boltzmann scale of the simulated user (eq. 7.14)")
    p.add_argument("--p", type=float, default=0.9, help="accuracy of the simulated user (eq. 6.2)")
    p.add_argument("--p-hat", type=float, default=0.85, help="accuracy the learner assumes (MERR, regret)")
    p.add_argument("--beta-hat", type=float, default=None, help="scale the learner assumes (MVR, entropy)")
    p.add_argument(
        "--model",
        choices=("accuracy", "logistic"),
        default="accuracy",
        help="the user model MERR, regret and random assume (logistic: Boltzmann with --beta-hat; MVR: "
        "Sadigh's; entropy: logistic)",
    )
    p.add_argument("--region-prior", choices=REGION_PRIORS, default="volume", help="MERR's prior over regions")
    p.add_argument(
        "--min-accuracy",
        type=float,
        default=MIN_ACCURACY,
        help="answerability guard: the least posterior-predicted P(correct) of a query "
        "(default 0: off; 0.55 drops predicted coin flips)",
    )
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--trials", type=int, default=20)
    p.add_argument("--samples", type=int, default=0, help="prior weights added to the file's (default: 1000 if none)")
    p.add_argument("--per-iteration", type=int, default=8, help="new weights per query (regret-incremental)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("out/learn"))
    add_candidate_arguments(p)
    p.set_defaults(run=run)


def read_source(args: argparse.Namespace, path: Path) -> tuple[CandidateFile, str]:
    """The candidate file under the options, and the regret form: the chosen one, or the sense's default."""
    source = load_candidates(path, sense=args.sense, prior=args.prior, tolerance=args.tolerance)
    form = args.regret_form or ("ratio" if source.sense == "cost" else "difference")
    return source, form


def hidden_weights(spec: str, source: CandidateFile) -> HiddenWeights:
    """``--users``: ``prior``, ``file`` (the file's weights) or the path of a K x D list (.npy or text)."""
    if spec == "prior":
        return HiddenWeights(source.prior)
    if spec == "file":
        if source.weights is None:
            raise InvalidInput("users", "a candidate file with weights for --users file", "no weights array")
        return HiddenWeights(source.prior, source.weights)
    path = Path(spec)
    try:
        listed = np.load(path, allow_pickle=False) if path.suffix == ".npy" else np.loadtxt(path, ndmin=2)
    except (OSError, ValueError) as exc:
        raise FormatError(spec, "file", "prior, file, or a .npy or text file of K x D weights") from exc
    listed = np.atleast_2d(np.asarray(listed, dtype=np.float64))
    if listed.shape[1] != source.prior.dim:
        raise InvalidInput("users", f"weights of dimension {source.prior.dim}", listed.shape)
    return HiddenWeights(source.prior, listed)


def run(args: argparse.Namespace) -> int:
    if args.iterations < 1 or args.trials < 1:
        raise InvalidInput("iterations", "at least one iteration and one trial", (args.iterations, args.trials))
    source, form = read_source(args, args.candidates)
    users = hidden_weights(args.users, source)
    names = [s.strip() for s in args.strategy.split(",") if s.strip()]
    configs = [
        LearnerConfig(
            s,
            p_hat=args.p_hat,
            beta_hat=args.beta_hat or args.beta,
            per_iteration=args.per_iteration,
            model=args.model if s in MODELS_OF and args.model in MODELS_OF[s] else None,
            regret_form=form,
            region_prior=args.region_prior,
            min_accuracy=args.min_accuracy,
        )
        for s in names
    ]
    args.out.mkdir(parents=True, exist_ok=True)
    n, d = source.features.shape
    print(
        f"{args.candidates}: {n} distinct candidates (tolerance {source.tolerance:g}), D = {d}, features are "
        f"{source.sense}s; prior {source.prior.describe()}; users {users.describe()}, {args.user} "
        f"(beta {args.beta}, p {args.p}); regret and path error: {FORM_TEXT[form]}; "
        f"{args.trials} trials x {args.iterations} iterations"
    )
    records: dict[str, list[SessionRecord]] = {}
    for cfg in configs:
        runs = []
        for trial in tqdm(range(args.trials), desc=cfg.strategy, unit="trial"):
            rng = np.random.default_rng([args.seed, trial])
            user = SimulatedUser(users.draw(trial, rng), args.user, p=args.p, beta=args.beta)
            pool = None if cfg.strategy == "regret-incremental" else source.pool(rng, args.samples)
            runs.append(
                simulate(cfg, FileOracle(source), user, iterations=args.iterations, rng=rng, pool=pool, error_form=form)
            )
        records[cfg.strategy] = runs
    print_table(records, form)
    write_csv(args.out / "sessions.csv", records, form)
    plot(args.out / "errors.png", records, f"{args.candidates.name}: {args.user} user", form)
    print(f"results: {args.out / 'sessions.csv'}, {args.out / 'errors.png'}")
    return 0


def print_table(records: dict[str, list[SessionRecord]], form: str) -> None:
    for name, runs in records.items():
        we = np.array([r.weight_error for r in runs])
        pe = np.array([r.path_error for r in runs])
        print(
            f"\n{name}: iteration  weight error mean/median  alignment   path error ({form}) mean/median"
            "  relative reward  P(correct)  coin flips"
        )
        for k in range(we.shape[1]):
            pc = np.array([r.p_correct[k] for r in runs])
            asked = pc[np.isfinite(pc)]
            flips = float(np.mean(asked < COIN_FLIP)) if asked.size else float("nan")
            al = np.mean([r.alignment[k] for r in runs])
            rr = np.mean([r.relative_reward[k] for r in runs])
            print(
                f"  {k + 1:>9}  {we[:, k].mean():>10.3f} {np.median(we[:, k]):>7.3f}  {al:>9.3f}   "
                f"{pe[:, k].mean():>13.3f} {np.median(pe[:, k]):>7.3f}  {rr:>15.3f}  {np.nanmean(pc):>10.2f}  "
                f"{flips:>10.0%}"
            )


def write_csv(path: Path, records: dict[str, list[SessionRecord]], form: str) -> None:
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(
            ["strategy", "trial", "iteration", "weight_error", "alignment", "path_error", "error_form",
             "relative_reward", "p_correct", "calls"]
        )  # fmt: skip
        for name, runs in records.items():
            for t, r in enumerate(runs):
                for k in range(len(r.path_error)):
                    w.writerow(
                        [name, t, k + 1, r.weight_error[k], r.alignment[k], r.path_error[k], form,
                         r.relative_reward[k], r.p_correct[k], r.calls[k]]
                    )  # fmt: skip


def plot(path: Path, records: dict[str, list[SessionRecord]], title: str, form: str) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for name, runs in records.items():
        series = ([r.alignment for r in runs], [r.path_error for r in runs], [r.relative_reward for r in runs])
        for ax, values in zip(axes, series, strict=True):
            a = np.array(values)
            x = np.arange(1, a.shape[1] + 1)
            (line,) = ax.plot(x, a.mean(axis=0), label=f"{name} mean")
            ax.plot(x, np.median(a, axis=0), "--", color=line.get_color(), label=f"{name} median")
    labels = ("alignment m", f"path error (eq. 7.4, {form})", "relative reward")
    for ax, label in zip(axes, labels, strict=True):
        ax.set_xlabel("iteration")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[2].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
