"""``prefleet learn --candidates FILE``: simulated probabilistic learning sessions on a finite candidate set.

The file is an ``.npz`` with ``features`` (N x D), optionally ``weights`` (N x D, the weight each
candidate is optimal for) and ``lower``/``upper`` (D,), the prior box (default [0, 1]^D). Each
trial draws hidden user weights uniformly from the box and answers ``--iterations`` queries;
the command prints the mean and median weight error (eq. 7.3) and path error (eq. 7.4) per
iteration and writes ``sessions.csv`` and ``errors.png`` to ``--out``.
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

from shared.errors import InvalidInput
from shared.experiments.probabilistic import FileOracle, SessionRecord, simulate
from shared.learning.probabilistic.candidates import load_candidates
from shared.learning.probabilistic.learners import STRATEGIES, LearnerConfig
from shared.learning.probabilistic.users import USER_MODELS, SimulatedUser


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("learn", help=help_text)
    p.add_argument("--candidates", type=Path, required=True, help=".npz with features (N x D) [, weights]")
    p.add_argument("--strategy", default="regret", help="one or more of " + ", ".join(STRATEGIES) + " (comma list)")
    p.add_argument("--user", default="boltzmann", choices=USER_MODELS, help="the simulated user model")
    p.add_argument("--beta", type=float, default=1.0, help="Boltzmann scale of the simulated user (eq. 7.14)")
    p.add_argument("--p", type=float, default=0.9, help="accuracy of the simulated user (eq. 6.2)")
    p.add_argument("--p-hat", type=float, default=0.85, help="accuracy the learner assumes (MERR, regret)")
    p.add_argument("--beta-hat", type=float, default=None, help="scale the learner assumes (MVR, entropy)")
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--trials", type=int, default=20)
    p.add_argument("--samples", type=int, default=0, help="prior weights added to the file's (default: 1000 if none)")
    p.add_argument("--per-iteration", type=int, default=8, help="new weights per query (regret-incremental)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("out/learn"))
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if args.iterations < 1 or args.trials < 1:
        raise InvalidInput("iterations", "at least one iteration and one trial", (args.iterations, args.trials))
    source = load_candidates(args.candidates)
    names = [s.strip() for s in args.strategy.split(",") if s.strip()]
    configs = [
        LearnerConfig(s, p_hat=args.p_hat, beta_hat=args.beta_hat or args.beta, per_iteration=args.per_iteration)
        for s in names
    ]
    args.out.mkdir(parents=True, exist_ok=True)
    print(
        f"{args.candidates}: {source.features.shape[0]} distinct candidates, D = {source.features.shape[1]}; "
        f"user {args.user} (beta {args.beta}, p {args.p}); {args.trials} trials x {args.iterations} iterations"
    )
    records: dict[str, list[SessionRecord]] = {}
    for cfg in configs:
        runs = []
        for trial in tqdm(range(args.trials), desc=cfg.strategy, unit="trial"):
            rng = np.random.default_rng([args.seed, trial])
            w_user = rng.uniform(source.lower, source.upper)
            user = SimulatedUser(w_user, args.user, p=args.p, beta=args.beta)
            pool = None if cfg.strategy == "regret-incremental" else source.pool(rng, args.samples)
            runs.append(simulate(cfg, FileOracle(source), user, iterations=args.iterations, rng=rng, pool=pool))
        records[cfg.strategy] = runs
    print_table(records)
    write_csv(args.out / "sessions.csv", records)
    plot(args.out / "errors.png", records, f"{args.candidates.name}: {args.user} user")
    print(f"results: {args.out / 'sessions.csv'}, {args.out / 'errors.png'}")
    return 0


def print_table(records: dict[str, list[SessionRecord]]) -> None:
    for name, runs in records.items():
        we = np.array([r.weight_error for r in runs])
        pe = np.array([r.path_error for r in runs])
        print(f"\n{name}: iteration  weight error mean/median   path error mean/median   P(correct)")
        for k in range(we.shape[1]):
            pc = np.nanmean([r.p_correct[k] for r in runs])
            print(
                f"  {k + 1:>9}  {we[:, k].mean():>10.3f} {np.median(we[:, k]):>7.3f}   "
                f"{pe[:, k].mean():>10.3f} {np.median(pe[:, k]):>7.3f}   {pc:>9.2f}"
            )


def write_csv(path: Path, records: dict[str, list[SessionRecord]]) -> None:
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["strategy", "trial", "iteration", "weight_error", "path_error", "p_correct", "calls"])
        for name, runs in records.items():
            for t, r in enumerate(runs):
                for k in range(len(r.path_error)):
                    w.writerow([name, t, k + 1, r.weight_error[k], r.path_error[k], r.p_correct[k], r.calls[k]])


def plot(path: Path, records: dict[str, list[SessionRecord]], title: str) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for name, runs in records.items():
        for ax, values in zip(axes, ([r.weight_error for r in runs], [r.path_error for r in runs]), strict=True):
            a = np.array(values)
            x = np.arange(1, a.shape[1] + 1)
            (line,) = ax.plot(x, a.mean(axis=0), label=f"{name} mean")
            ax.plot(x, np.median(a, axis=0), "--", color=line.get_color(), label=f"{name} median")
    for ax, label in zip(axes, ("weight error (eq. 7.3)", "path error (eq. 7.4)"), strict=True):
        ax.set_xlabel("iteration")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
