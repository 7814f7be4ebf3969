"""A* heuristics that hold for every weight vector within the bounds of thesis 5.2.2.

Thesis 3.1 plans with Dijkstra because a geometric heuristic (distance over top speed) is
useless once rule weights can make edges arbitrarily cheap: a lane reward near its lower bound
makes a lane edge cost ``eps t(e)``. The heuristic here is not geometric. Rule features are
non-negative (seconds or metres of violation), penalty weights are ``>= 0`` and reward weights
``>= l``, so every edge costs at least

    ``c_floor(e) = max(0, t(e) + sum_{i reward} Phi[e, i] l_i)``   (seconds),

whatever weights within the bounds are planned with. The exact cost-to-goal under
``c_floor``, ``h(v) = min_P sum_{e in P} c_floor(e)`` over paths from ``v`` to a goal state, is
then a consistent heuristic for every such weight vector (``h(u) <= c_floor(u, v) + h(v) <= c(u,
v) + h(v)``), and A* with it returns the same optimal cost as Dijkstra. One backward Dijkstra per
goal (about 40 ms on the bundled warehouse's 409,614 edges) serves every plan to that goal on
this graph and feature matrix; a plan guided by it expands a band around the optimal path
instead of the two balls of the bidirectional search (on the warehouse 0.1-0.8 ms per plan for
weights at the bounds' corners, 3-5 ms for random ones, against 4-9 ms).

A plan's costs are checked against ``c_floor`` (one vectorised comparison) before the heuristic
is used; costs below it anywhere (weights outside the bounds, or another cost such as a driving
style's) are planned without it.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict

import numpy as np
import numpy.typing as npt

from shared.planning._dijkstra import distances

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

GUIDED_GOALS = 32
"""Goals whose heuristic a planner keeps (one float64 per state each: about 1 MB on the bundled
warehouse)."""


class GoalGuide:
    """Heuristics ``h`` per goal-state set for one graph and its lowest edge costs ``c_floor``.

    Parameters
    ----------
    floor:
        ``c_floor(e) >= 0`` per edge (seconds), a lower bound on every cost array planned with.
    rev_indptr, rev_edge, edge_src:
        The graph's in-edge index (as :attr:`MotionGraph.reverse_index`) and edge tails.
    capacity:
        Goal sets kept, least recently used first out; 0 disables guidance.
    """

    def __init__(
        self,
        floor: FloatArray,
        rev_indptr: IntArray,
        rev_edge: IntArray,
        edge_src: npt.NDArray[np.int32],
        capacity: int = GUIDED_GOALS,
    ) -> None:
        self.floor = np.ascontiguousarray(np.maximum(floor, 0.0), dtype=np.float64)
        self._rev = (rev_indptr, rev_edge, edge_src)
        self.capacity = capacity
        self._items: OrderedDict[bytes, FloatArray] = OrderedDict()
        self._lock = threading.Lock()
        self.built = 0

    @property
    def nbytes(self) -> int:
        """Bytes of the heuristics held."""
        with self._lock:
            return sum(h.nbytes for h in self._items.values())

    def admits(self, costs: FloatArray) -> bool:
        """Whether ``costs >= c_floor`` on every edge (then ``h`` is consistent for them)."""
        return bool(self.capacity) and bool(np.all(costs >= self.floor))

    @staticmethod
    def admits_weights(w: FloatArray, lower: FloatArray) -> bool:
        """Whether ``t + Phi w >= c_floor`` follows from the weights alone: ``w >= min(l, 0)`` on
        every constraint (``Phi >= 0``), ``+inf`` included. ``d`` comparisons instead of ``|E|``."""
        return bool(np.all(w >= np.minimum(lower, 0.0)))

    def heuristic(self, targets: IntArray) -> FloatArray:
        """``h(v)``: the cheapest ``c_floor`` cost from every state ``v`` to any of ``targets``
        (+inf where none is reachable), computed once per goal set."""
        key = np.ascontiguousarray(np.sort(targets), dtype=np.int64).tobytes()
        with self._lock:
            h = self._items.get(key)
            if h is not None:
                self._items.move_to_end(key)
                return h
        h = np.empty(self._rev[0].shape[0] - 1, dtype=np.float64)
        distances(*self._rev, self.floor, np.ascontiguousarray(targets, dtype=np.int64), h)
        h.flags.writeable = False
        with self._lock:
            self._items[key] = h
            self.built += 1
            while len(self._items) > self.capacity:
                self._items.popitem(last=False)
        return h


def floor_key(floor: FloatArray) -> bytes:
    """A digest of a floor: planners whose floors are equal (spec versions that differ only in
    weights) can share one :class:`GoalGuide`."""
    return hashlib.blake2b(np.ascontiguousarray(floor, dtype=np.float64).tobytes(), digest_size=20).digest()


def floor_costs(duration: FloatArray, phi_reward_bound: FloatArray) -> FloatArray:
    """``c_floor(e) = max(0, t(e) + (Phi l_-)(e))`` from the edge durations and ``Phi`` times the
    negative parts of the lower bounds, ``l_- = min(l, 0)`` (seconds)."""
    return np.maximum(0.0, np.asarray(duration, dtype=np.float64) + phi_reward_bound)
