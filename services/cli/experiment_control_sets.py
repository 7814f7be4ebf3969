"""``prefleet experiment control-sets``: thesis 8.3, control sets learned from demonstrations.

Three simulated users (aggressive, cautious, moderate) demonstrate three drives each in a
training environment; per trial the estimate ``w_hat`` (eq. 8.11), an MKSCS per ``k`` and a
naive random weight with its own MKSCS are evaluated on the training tasks and on the tasks of
two test environments (``shared/experiments/control_sets.py``). Everything is seeded;
``bench/reports/control-sets/`` holds the committed run.
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from tqdm import tqdm

from services.cli import report_control_sets as rc
from services.cli.reports import finish_report
from shared.control_sets.demonstrations import DRIVERS
from shared.experiments.control_sets import Experiment, Setup, TrialResult

DEFAULT_TRIALS = 40


def add_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("control-sets")
    g.add_argument("--ks", default="25,50,100", help="control-set sizes k (connections per start)")
    g.add_argument("--prior-samples", type=int, default=10, help="prior samples N of the estimate (eq. 8.11)")
    g.add_argument("--milp-seconds", type=float, default=10.0, help="time limit of each MILP (wall clock)")
    g.add_argument(
        "--milp-max-vars", type=int, default=60_000, help="larger MILPs are not attempted (a heuristic set is used)"
    )
    g.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="trials run at once (processes)")


_WORKER: dict[str, Experiment] = {}  # a pool process's experiment


def _start(setup: Setup) -> None:
    _WORKER["experiment"] = Experiment(setup)


def _trial(trial: int, user: int) -> TrialResult:
    return _WORKER["experiment"].trial(DRIVERS[user], trial)


def _ks(text: str) -> tuple[int, ...]:
    try:
        ks = tuple(sorted({int(v) for v in text.split(",") if v.strip()}))
    except ValueError:
        raise SystemExit(f"prefleet experiment: --ks: expected comma-separated integers, got {text!r}") from None
    if not ks or min(ks) < 1:
        raise SystemExit(f"prefleet experiment: --ks: expected positive sizes, got {text!r}")
    return ks


def run(args: argparse.Namespace) -> int:
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    trials = args.trials
    setup = Setup(
        trials=trials,
        ks=_ks(args.ks),
        samples=args.prior_samples,
        milp_seconds=args.milp_seconds,
        milp_max_variables=args.milp_max_vars,
        seed=args.seed,
    )
    experiment = Experiment(setup)
    jobs = [(trial, user) for trial in range(trials) for user in range(len(DRIVERS))]
    done: dict[tuple[int, int], TrialResult] = {}
    # each trial seeds its own generator, so the results do not depend on --jobs
    with (
        tqdm(total=len(jobs), desc="control sets", unit="trial") as bar,
        ProcessPoolExecutor(max(1, args.jobs), initializer=_start, initargs=(setup,)) as pool,
    ):
        futures = {pool.submit(_trial, *job): job for job in jobs}
        for future in as_completed(futures):
            done[futures[future]] = future.result()
            bar.update()
    results = [done[job] for job in jobs]
    info: dict[str, Any] = {"setup": setup, "experiment": experiment, "seconds": time.perf_counter() - started}
    command = (
        f"prefleet experiment control-sets --trials {trials} --ks {','.join(map(str, setup.ks))} "
        f"--prior-samples {setup.samples} --milp-seconds {setup.milp_seconds:g} "
        f"--milp-max-vars {setup.milp_max_variables} --seed {setup.seed}"
    )
    finish_report(args.out, rc.write_report(args.out, results, info), command, started)
    return 0
