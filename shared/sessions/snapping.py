"""An operator's correction as a path of the lattice (planner workers; thesis 9.1, 10.2).

A correction arrives as via-points (snapped to the cheapest path through them in order,
:func:`shared.learning.corrections.snap.snap`), as a drawn sub-path joined to a shown path
(:func:`~shared.learning.corrections.snap.join_drawn`), or as the edges of a path snapped
before (checked: connected, from the task's start to its goal). The weights are the session's
current ones, so the parts the operator did not draw follow what was learned so far.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.learning.corrections.snap import join_drawn, snap
from shared.planning.dijkstra import InProcessPlanner
from shared.planning.task import PlanResult, Task

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
MAX_POINTS = 500


def _points(field: str, xy: FloatArray, least: int) -> list[tuple[float, float]]:
    if xy.ndim != 2 or xy.shape[1] != 2 or not least <= xy.shape[0] <= MAX_POINTS:
        got = f"{xy.shape[0]} points" if (xy.ndim == 2 and xy.shape[1] == 2) or xy.size == 0 else list(xy.shape)
        raise InvalidInput(field, f"{least} to {MAX_POINTS} points [x, y] in metres", got)
    return [(float(x), float(y)) for x, y in xy]


def checked_path(planner: InProcessPlanner, task: Task, edges: IntArray, w: FloatArray, field: str) -> PlanResult:
    """The path of ``edges`` if it is connected and runs from ``task``'s start to its goal."""
    g = planner.graph
    e = np.asarray(edges, dtype=np.int64)
    if e.size == 0:
        raise InvalidInput(field, "a path of at least one edge")
    if int(e.min()) < 0 or int(e.max()) >= g.n_edges:
        raise InvalidInput(field, f"edge ids of this lattice (0..{g.n_edges - 1})")
    if not bool(np.all(g.edge_dst[e[:-1]] == g.edge_src[e[1:]])):
        raise InvalidInput(field, "a connected sequence of edges")
    if int(g.edge_src[e[0]]) not in set(planner.resolve_start(task).tolist()):
        raise InvalidInput(field, f"a path from the start of task {task.task_id}")
    if int(g.edge_dst[e[-1]]) not in set(planner.resolve_goal(task).tolist()):
        raise InvalidInput(field, f"a path to the goal of task {task.task_id}")
    return planner.path_result(task.task_id, e, w)


def snap_correction(
    planner: InProcessPlanner,
    task: Task,
    w: FloatArray,
    *,
    via: FloatArray | None = None,
    drawn: FloatArray | None = None,
    shown: IntArray | None = None,
    edges: IntArray | None = None,
) -> PlanResult:
    """The correction as a lattice path of ``task`` (see the module); exactly one of via, drawn, edges."""
    if sum(x is not None for x in (via, drawn, edges)) != 1:
        raise InvalidInput("correction", "exactly one of via, drawn or edges")
    wv = np.asarray(w, dtype=np.float64)
    if wv.shape != (planner.dim,):
        raise InvalidInput("weights", f"a vector of {planner.dim} weights", list(wv.shape))
    if via is not None:
        return snap(planner, task, _points("via", via, 1), wv)
    if drawn is not None:
        if shown is None:
            raise InvalidInput("shown", "the edges of the shown path the drawn sub-path is joined to")
        base = checked_path(planner, task, shown, wv, "shown")
        return join_drawn(planner, base, _points("drawn", drawn, 2), wv)
    assert edges is not None
    return checked_path(planner, task, edges, wv, "edges")
