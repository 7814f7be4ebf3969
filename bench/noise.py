"""Noise benchmark: how often a session with a fallible operator ends in a worse specification.

On the Nav2 depot with all its rules (violations in seconds), simulated operators hold hidden
weights (penalties log-uniform over 0.03-30 s per second of violation, lane rewards up to their
bound) and give the wrong answer to 10 % of the queries. Each session (6 tasks between route
nodes, 20 queries) is answered to its end and its revision accepted; the session counts as
*worse* when the accepted specification's paths cost the operator more, on average over the
tasks, than the initial paths (every rule obeyed). The same sessions, operators and mistakes run
under two publishing policies: ``at once`` (every answer counts when given, the behaviour before
answers were confirmed) and ``confirmed`` (an answer that approves a new path or contradicts the
evidence is asked again first). The last line is the ratio of the two shares (target: at most
5 % worse under ``confirmed``). In-process: the session application with in-memory ports.
Run: ``./dev bench noise [--sessions N] [--strategies deterministic,merr]``.
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor
from functools import partial

import numpy as np
from tqdm import tqdm

from shared.contracts.common import LatticeSettings, TaskMsg
from shared.contracts.learner import SessionCreate
from shared.lattice import LatticeConfig, build_lattice
from shared.maps.grid import PointOfInterest
from shared.planning import InProcessPlanner, Pose, Task
from shared.rules.features import feature_matrix
from shared.sessions.local import LocalPlanner
from shared.sessions.memory import World
from shared.sites.depot import depot_site

WRONG = {"a": "b", "b": "a", "same": "a"}


def session(
    local: LocalPlanner, pois: list[PointOfInterest], *, strategy: str, publish: str, seed: int, wrong: float
) -> tuple[bool, float]:
    """(worse, relative gain) of one session; the operator and its mistakes depend on ``seed`` only."""
    rng = np.random.default_rng(seed)
    table = local.constraints().constraints
    signs = np.array([c.sign for c in table])
    lower = np.array([c.lower for c in table])
    w = np.where(signs > 0, 10 ** rng.uniform(-1.5, 1.5, signs.size), rng.uniform(0.0, 1.0, signs.size) * lower)
    picks = rng.choice(len(pois), size=(6, 2), replace=False)
    tasks = [  # two route nodes may share a position: such a pair is no task
        Task(f"t{k}", Pose(pois[a].x, pois[a].y), Pose(pois[b].x, pois[b].y))
        for k, (a, b) in enumerate(picks)
        if (pois[a].x, pois[a].y) != (pois[b].x, pois[b].y)
    ]
    mistakes = rng.random(64) < wrong  # the k-th answer is wrong when mistakes[k]
    world = World()
    world.add("depot", local)
    svc = world.service()
    req = SessionCreate(
        session_id="s",
        spec_id="depot",
        tasks=[TaskMsg.of(t) for t in tasks],
        strategy=strategy,
        budget=20,
        seed=seed,
        publish=publish,
    )
    view = svc.create(req)
    k = 0
    while not view.done and view.pending is not None:
        q = view.pending
        ca, cb = q.a.travel_time + np.dot(q.a.phi, w), q.b.travel_time + np.dot(q.b.phi, w)
        choice = "same" if abs(ca - cb) < 1e-9 else ("a" if ca < cb else "b")
        if mistakes[k]:
            choice = WRONG[choice]
        k += 1
        view = svc.answer("s", q.iteration, choice)
    initial = np.array([c.initial for c in table])
    written = svc.accept("s", "bench").weights or [None] * len(table)  # None: as the rule is written
    accepted = np.array([w0 if x is None else x for w0, x in zip(initial, written, strict=True)])
    before, after = local.plan_batch(tasks, np.vstack([initial, accepted]))
    c0 = np.mean([r.travel_time + r.phi @ w for r in before])
    c1 = np.mean([r.travel_time + r.phi @ w for r in after])
    return bool(c1 > c0 * (1 + 1e-9)), float(1 - c1 / c0)


_SITE: dict[str, tuple[LocalPlanner, list[PointOfInterest]]] = {}  # a worker process's depot


def _start(local: LocalPlanner, pois: list[PointOfInterest]) -> None:
    _SITE["depot"] = (local, pois)


def _session(seed: int, *, strategy: str, publish: str, wrong: float) -> tuple[bool, float]:
    return session(*_SITE["depot"], strategy=strategy, publish=publish, seed=seed, wrong=wrong)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sessions", type=int, default=40, help="sessions per strategy and policy")
    parser.add_argument("--strategies", default="deterministic,merr")
    parser.add_argument("--wrong", type=float, default=0.10, help="share of wrong answers")
    parser.add_argument("--seed", type=int, default=11)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="sessions run at once (processes)")
    args = parser.parse_args()
    site = depot_site()
    graph = build_lattice(site.grid, LatticeConfig())
    lattice = LatticeSettings.of(LatticeConfig())
    local = LocalPlanner(
        InProcessPlanner(graph, feature_matrix(graph, site.spec)), site.spec, map_hash="0" * 64, lattice=lattice
    )
    pois = list(site.grid.points_of_interest)
    print(
        f"depot: {len(site.spec.rules)} rules, {local.dim} constraints; {args.sessions} sessions per strategy and"
        f" policy, {args.wrong:.0%} wrong answers"
    )
    ratios = []
    seeds = [args.seed + n for n in range(args.sessions)]
    # one pool of workers for every run: each holds the depot's lattice from its start
    with ProcessPoolExecutor(max(1, args.jobs), initializer=_start, initargs=(local, pois)) as pool:
        for strategy in args.strategies.split(","):
            shares = {}
            for publish in ("at once", "confirmed"):
                started = time.perf_counter()
                one = partial(_session, strategy=strategy, publish=publish, wrong=args.wrong)
                runs = list(tqdm(pool.map(one, seeds), total=len(seeds), desc=f"{strategy}, {publish}", leave=False))
                worse = sum(r[0] for r in runs) / len(runs)
                gain = float(np.mean([r[1] for r in runs]))
                shares[publish] = worse
                print(
                    f"  {strategy:14s} {publish:10s} worse than the initial spec: {worse:5.1%} of sessions"
                    f"  (mean gain {gain:+.1%}; {time.perf_counter() - started:.0f} s)"
                )
            ratios.append(shares["at once"] / max(shares["confirmed"], 1 / args.sessions))
    print(f"worse sessions, answers counted at once / answers confirmed: {min(ratios):.1f}x or more")


if __name__ == "__main__":
    main()
