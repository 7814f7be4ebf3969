"""A bounded memo of optimal paths: the same task under the same weights is planned once.

A learning session plans the same (task, weight vector) pairs again and again: the approved
paths under the current weights are re-planned for the reply, the robots and the next query's
search; the query searches of consecutive answers share their first candidates. On the bundled
warehouse a deterministic session repeats 43 % of its searches (497 searches, 284 distinct, over
four sessions of ten answers). For a fixed graph and feature matrix the optimum is a function of
the start states, the goal states and the weights, so the memo's key is exactly those bytes; a
hit returns the stored :class:`~shared.planning.task.PlanResult` (its arrays are made read-only)
under the asking task's id.

There are two: each planner worker keeps a :class:`PlanMemo` per spec version (keyed by start
and goal states), and the learner keeps one for the queries of all its sessions behind a
:class:`MemoPlanner` (keyed by scope and task poses), so that a repeated pair is answered
before it crosses the bus, whichever worker planned it first.

The learner's memo also answers pairs it never planned when optimality carries over: rule
features are non-negative (seconds or metres of violation), so raising weights never makes a
path cheaper, and a path the raise does not touch stays optimal (:meth:`MemoPlanner.carried`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import threading
from collections import OrderedDict, deque
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from shared.planning.protocol import Planner
from shared.planning.task import PlanResult, Task

RECENT = 8
"""Optima remembered per task for carrying optimality over to raised weights."""

PLAN_MEMO_ENTRIES = 1024
"""Default capacity of a planner worker's memo per spec version (a path of 100 states holds
about 7 KB, so a full memo about 7 MB)."""


def memo_key(sources: npt.NDArray[np.int64], targets: npt.NDArray[np.int64], w: npt.NDArray[np.float64]) -> bytes:
    """A digest of the start states, goal states and weights (float64 bytes; -0.0 == 0.0)."""
    h = hashlib.blake2b(digest_size=20)
    for part in (np.ascontiguousarray(sources, np.int64), np.ascontiguousarray(targets, np.int64)):
        h.update(part.size.to_bytes(8, "little"))
        h.update(part.tobytes())
    h.update(np.ascontiguousarray(w, np.float64).__add__(0.0).tobytes())
    return h.digest()


class PlanMemo:
    """Least-recently-used memo of plan results, safe for several threads.

    Parameters
    ----------
    capacity:
        Entries kept; 0 disables the memo.
    """

    def __init__(self, capacity: int = PLAN_MEMO_ENTRIES) -> None:
        if capacity < 0:
            raise ValueError("capacity must be >= 0")
        self.capacity = capacity
        self.hits = 0
        self.misses = 0
        self.carried = 0  # misses answered by a stored path proven optimal for the new weights
        self._items: OrderedDict[bytes, PlanResult] = OrderedDict()
        self._recent: OrderedDict[bytes, deque[tuple[npt.NDArray[np.float64], PlanResult]]] = OrderedDict()
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._items)

    def get(self, key: bytes, task_id: str) -> PlanResult | None:
        """The stored result under ``task_id``, or None."""
        if not self.capacity:
            return None
        with self._lock:
            res = self._items.get(key)
            if res is None:
                self.misses += 1
                return None
            self._items.move_to_end(key)
            self.hits += 1
        return res if res.task_id == task_id else dataclasses.replace(res, task_id=task_id)

    def clear(self) -> None:
        """Forget every entry (the counts stay)."""
        with self._lock:
            self._items.clear()
            self._recent.clear()

    def remember(self, task_key: bytes, w: npt.NDArray[np.float64], res: PlanResult) -> None:
        """Keep ``(w, res)`` among the last :data:`RECENT` optima of one task (``task_key``: scope
        and poses, no weights), for :meth:`MemoPlanner.carried`."""
        if not self.capacity:
            return
        w = np.array(w, dtype=np.float64)
        w.flags.writeable = False
        with self._lock:
            recent = self._recent.get(task_key)
            if recent is None:
                recent = self._recent[task_key] = deque(maxlen=RECENT)
            recent.append((w, res))
            self._recent.move_to_end(task_key)
            while len(self._recent) > self.capacity:
                self._recent.popitem(last=False)

    def recent(self, task_key: bytes) -> list[tuple[npt.NDArray[np.float64], PlanResult]]:
        """The remembered optima of one task, newest first."""
        with self._lock:
            return list(reversed(self._recent.get(task_key, ())))

    def put(self, key: bytes, res: PlanResult) -> None:
        """Store ``res`` (its arrays become read-only, so no caller can change a shared path)."""
        if not self.capacity:
            return
        for arr in (res.states, res.edges, res.primitives, res.arrival, res.phi, res.poses):
            arr.flags.writeable = False
        with self._lock:
            self._items[key] = res
            self._items.move_to_end(key)
            while len(self._items) > self.capacity:
                self._items.popitem(last=False)


def task_memo_key(scope: bytes, task: Task, w: npt.NDArray[np.float64] | None) -> bytes:
    """A digest of a scope (the graph and features planned on), the task's start and goal poses and
    the weights (float64 bytes; -0.0 == 0.0; None: the task alone). Two tasks with the same poses
    share an entry."""
    h = hashlib.blake2b(digest_size=20)
    h.update(len(scope).to_bytes(8, "little"))
    h.update(scope)
    for pose in (task.start, task.goal):
        h.update(repr((float(pose.x), float(pose.y), pose.heading, pose.speed)).encode())
    if w is not None:
        h.update(np.ascontiguousarray(w, np.float64).__add__(0.0).tobytes())
    return h.digest()


class MemoPlanner:
    """A :class:`~shared.planning.protocol.Planner` that asks ``inner`` only for the (task, weight)
    pairs its memo lacks.

    ``result[k][j]`` is the optimal path of task ``j`` under weight row ``k`` (thesis eq. 4.2), a
    function of the graph, the features, the task's poses and ``w_k`` alone; the memo keeps the
    first result found for each (``scope``, poses, ``w``). The missing pairs are planned in one
    ``inner.plan_batch`` per set of rows missing the same tasks, so a batch that is entirely new
    is one call, as without the memo. A learner keeps one per session: its queries re-plan the
    same tasks under the same weights (``argmin 1 . w`` while the feasible set keeps it, the
    rules' weights), and those answers then never leave the process.

    Parameters
    ----------
    inner:
        The planner asked for what the memo lacks.
    memo:
        Where results are kept (shared by the calls of one session).
    scope:
        What the results depend on besides tasks and weights (spec, version, lattice): entries of
        one scope are never returned for another.
    monotone:
        The inner planner's cost is a base cost plus ``phi(P) . w`` with a non-negative feature
        matrix (the rules' features), so :meth:`carried` may answer a miss.
    """

    def __init__(self, inner: Planner, memo: PlanMemo, scope: bytes, *, monotone: bool = False) -> None:
        self.inner, self.memo, self.scope, self.monotone = inner, memo, scope, monotone

    def carried(self, task: Task, w: npt.NDArray[np.float64], task_key: bytes | None = None) -> PlanResult | None:
        """A remembered optimum of ``task`` that is provably optimal under ``w`` as well.

        With ``Phi >= 0`` the cost ``c(Q, w) = t(Q) + phi(Q) . w`` (thesis eq. 4.3; ``t`` may be any
        cost that does not depend on ``w``, e.g. a driving style's) is non-decreasing in every
        weight. If ``P`` is optimal under ``w0``, ``w >= w0`` componentwise
        and ``(w - w0) . phi(P) = 0``, then for every path ``Q``
        ``c(Q, w) >= c(Q, w0) >= c(P, w0) = c(P, w)``: ``P`` is optimal under ``w``, with the same
        edges, time and violations, and the cost under ``w`` (seconds). A learning session's
        ``argmin 1 . w`` mostly moves this way: an answer raises the weights of the rules it
        bounds, and the tasks whose paths break none of them keep their paths. Ties aside (another
        path of equal cost), the result is the one a search would return.
        """
        if not self.monotone:
            return None
        task_key = task_key if task_key is not None else task_memo_key(self.scope, task, None)
        for w0, res in self.memo.recent(task_key):
            dw = w - w0
            scale = max(1.0, abs(res.cost))
            if w0.shape == w.shape and float(dw.min(initial=0.0)) >= 0.0 and abs(float(dw @ res.phi)) <= 1e-12 * scale:
                cost = float(res.cost + dw @ res.phi)  # c(P, w0) + (w - w0) . phi(P): any base cost
                return dataclasses.replace(res, task_id=task.task_id, cost=cost)
        return None

    @property
    def dim(self) -> int:
        return self.inner.dim

    def plan_batch(self, tasks: Sequence[Task], weights: npt.NDArray[np.float64]) -> list[list[PlanResult]]:
        wm = np.atleast_2d(np.asarray(weights, dtype=np.float64))
        keys = [[task_memo_key(self.scope, t, w) for t in tasks] for w in wm]
        task_keys = [task_memo_key(self.scope, t, None) for t in tasks]
        out: list[list[PlanResult | None]] = [
            [self.memo.get(key, t.task_id) for key, t in zip(row, tasks, strict=True)] for row in keys
        ]
        groups: dict[tuple[int, ...], list[int]] = {}
        first: dict[bytes, tuple[int, int]] = {}  # a pair asked twice in the batch is planned once
        for k, row in enumerate(out):
            missing = []
            for j, r in enumerate(row):
                if r is None and (carried := self.carried(tasks[j], wm[k], task_keys[j])) is not None:
                    self.memo.carried += 1
                    self.memo.put(keys[k][j], carried)
                    row[j] = carried
                elif r is None and first.setdefault(keys[k][j], (k, j)) == (k, j):
                    missing.append(j)
            if missing:
                groups.setdefault(tuple(missing), []).append(k)
        found: dict[bytes, PlanResult] = {}
        for group, rows in groups.items():
            planned = self.inner.plan_batch([tasks[j] for j in group], wm[rows])
            for k, got in zip(rows, planned, strict=True):
                for j, res in zip(group, got, strict=True):
                    self.memo.put(keys[k][j], res)
                    if self.monotone:
                        self.memo.remember(task_keys[j], wm[k], res)
                    found[keys[k][j]] = res
        return [
            [r if r is not None else self._as(found[key], t.task_id) for r, key, t in zip(row, ks, tasks, strict=True)]
            for row, ks in zip(out, keys, strict=True)
        ]

    @staticmethod
    def _as(res: PlanResult, task_id: str) -> PlanResult:
        return res if res.task_id == task_id else dataclasses.replace(res, task_id=task_id)
