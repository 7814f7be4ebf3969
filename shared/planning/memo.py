"""A bounded memo of optimal paths: the same task under the same weights is planned once.

A learning session plans the same (task, weight vector) pairs again and again: the approved
paths under the current weights are re-planned for the reply, the robots and the next query's
search; the query searches of consecutive answers share their first candidates. On the bundled
warehouse a deterministic session repeats 43 % of its searches (497 searches, 284 distinct, over
four sessions of ten answers). For a fixed graph and feature matrix the optimum is a function of
the start states, the goal states and the weights, so the memo's key is exactly those bytes; a
hit returns the stored :class:`~shared.planning.task.PlanResult` (its arrays are made read-only)
under the asking task's id.
"""

from __future__ import annotations

import dataclasses
import hashlib
import threading
from collections import OrderedDict

import numpy as np
import numpy.typing as npt

from shared.planning.task import PlanResult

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
        self._items: OrderedDict[bytes, PlanResult] = OrderedDict()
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
