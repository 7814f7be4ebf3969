"""Proposing a rule from a correction the specification cannot explain (thesis 10.2).

A correction ``Q`` of shown paths ``P^1, P^2`` is *explained* by the specification when some
weights of its feasible set ``F`` (eq. 5.3) make ``Q`` cheaper than each: ``F`` intersected with
the half-spaces ``(phi(Q) - phi(P^i)) w <= t(P^i) - t(Q) - eps`` (eq. 4.5) is not empty.

If it is empty, the correction is learned on the cost map instead (the QP of eqs. 9.11-9.12 from
``w = 1``, motion weights fixed at 1 since they are no rule of the specification), and the cells
whose weight moved form the proposal: cells with ``|w_j - 1|`` at least ``share`` of the largest
move, grouped into 8-connected components, leaving out penalised cells the correction itself
drives in and rewarded cells it does not (such a rule would not favour it); the component with
the largest total increase (a penalty; a reward only if nothing increased) becomes one polygon
(the union of its cells, each grown by 1 % so that cells touching at a corner join, minus small
disks around the correction's states, which may lie on a cell's corner) with one weight, the
mean ``w_j - 1`` of its cells: the extra cost per metre driven inside, i.e. the weight of an
``avoid_zone`` measured in metres (feature mode ``length``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely
from scipy import ndimage
from shapely.geometry import Polygon, box

from shared.errors import InvalidInput
from shared.learning.comparisons import Comparison, half_spaces
from shared.learning.corrections.costmap import CorrectionSpace, CostMap
from shared.learning.corrections.qp import CorrectionQP, QpOptimal
from shared.learning.feasible import FeasibleSetLP
from shared.learning.feedback import HalfSpaces
from shared.rules.model import Rule, RuleKind

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


def explained(lp: FeasibleSetLP, feasible: HalfSpaces, new: Sequence[Comparison], eps: float) -> bool:
    """Whether ``F`` with the comparisons of a correction still holds some weights."""
    rows = half_spaces(list(new), lp.dim, eps)
    return not lp.is_empty(np.vstack([feasible.a, rows.a]), np.concatenate([feasible.b, rows.b]))


@dataclass(frozen=True, eq=False)
class ProposedRule:
    """A connected group of cost-map cells as one polygon with one weight (``sign`` +1 penalty, -1 reward)."""

    polygon: Polygon
    cells: IntArray
    weight: float
    sign: int

    def to_rule(self, rule_id: str, name: str = "Proposed from a correction") -> Rule:
        """The proposal as an ``avoid_zone`` rule; the rule vocabulary has no reward zone."""
        if self.sign < 0:
            raise InvalidInput("proposal", "a penalty area (the rules have no reward zone)", "a reward area")
        return Rule(rule_id, RuleKind.AVOID_ZONE, self.polygon, name=name)


def propose_rule(
    features: CorrectionSpace,
    corrections: Sequence[tuple[FloatArray, FloatArray]],
    *,
    lam: float = 0.5,
    eps: float = 0.01,
    share: float = 0.25,
    keep_out: FloatArray | None = None,
) -> ProposedRule | None:
    """The rule that explains ``corrections`` (pairs ``(x_P, x_Q)`` of correction features), or None.

    ``x = [phi, eta]`` as planned by the correction features' planner. Motion weights stay 1, so a
    row reads ``(phi(Q) - phi(P)) w <= -eps - (eta(Q) - eta(P)) . 1``. ``keep_out``: points (x, y
    in m, e.g. the correction's states) the polygon must not contain, not even on its boundary.
    """
    if not corrections:
        raise InvalidInput("corrections", "at least one (shown, corrected) pair")
    if not 0 < share <= 1:
        raise InvalidInput("share", "a fraction in (0, 1]", share)
    m = features.n_cells
    d = np.vstack([q - p for p, q in corrections])
    a, rhs = d[:, :m], -eps - d[:, m:].sum(axis=1)
    qp = CorrectionQP(m, 0, features.cost_map.neighbour_pairs(), lam=lam)
    result = qp.solve(a, rhs)
    if not isinstance(result, QpOptimal):
        return None
    delta = result.w - 1.0
    used = np.any(np.vstack([q[:m] for _, q in corrections]) > 0, axis=0)  # cells a correction drives in
    delta = np.where((delta > 0) & used, 0.0, delta)  # a penalty there would charge the correction too
    delta = np.where((delta < 0) & ~used, 0.0, delta)  # a reward elsewhere would not favour it
    groups = moved_groups(features.cost_map, delta, share)
    if not groups:
        return None
    cells, sign = groups[0]
    polygon = cells_polygon(features.cost_map, cells)
    if keep_out is not None and len(keep_out):
        holes = shapely.MultiPoint(np.asarray(keep_out, dtype=np.float64)[:, :2]).buffer(
            0.02 * features.cost_map.cell_m
        )
        cut = polygon.difference(holes)
        polygon = cut if isinstance(cut, Polygon) else max(cut.geoms, key=lambda g: g.area)  # type: ignore[attr-defined]
    return ProposedRule(polygon, cells, float(delta[cells].mean()), sign)


def moved_groups(cmap: CostMap, delta: FloatArray, share: float) -> list[tuple[IntArray, int]]:
    """8-connected groups of cells with ``sign * delta_j >= share * max |delta|``, heaviest first.

    Penalty groups (``delta > 0``, sign +1) come before reward groups (sign -1); within a sign,
    groups are ordered by their total ``|delta|``.
    """
    top = float(np.abs(delta).max()) if delta.size else 0.0
    if top <= 1e-9:
        return []
    out: list[tuple[float, IntArray, int]] = []
    for sign in (1, -1):
        moved = np.zeros(cmap.shape, dtype=bool)
        hit = sign * delta >= share * top
        moved[cmap.rc[hit, 0], cmap.rc[hit, 1]] = True
        labels, n = ndimage.label(moved, structure=np.ones((3, 3)))
        found = []
        for k in range(1, n + 1):
            rows, cols = np.nonzero(labels == k)
            cells = np.sort(cmap.lookup[rows, cols])
            found.append((float(np.abs(delta[cells]).sum()), cells, sign))
        out += sorted(found, key=lambda g: -g[0])
    return [(cells, sign) for _, cells, sign in out]


def cells_polygon(cmap: CostMap, cells: IntArray) -> Polygon:
    """The union of the cells' squares (each grown by 1 % so that corner neighbours join); the largest part."""
    grow = 0.01 * cmap.cell_m
    (ox, oy), s = cmap.origin, cmap.cell_m
    squares = [
        box(ox + c * s - grow, oy + r * s - grow, ox + (c + 1) * s + grow, oy + (r + 1) * s + grow)
        for r, c in cmap.rc[cells]
    ]
    union = shapely.union_all(squares)
    return union if isinstance(union, Polygon) else max(union.geoms, key=lambda g: g.area)  # type: ignore[attr-defined]


def penalty_zones(space: CorrectionSpace, w: FloatArray, *, share: float = 0.25, limit: int = 8) -> list[ProposedRule]:
    """A learned cost map as avoid zones: its ``limit`` heaviest penalty groups (``w_j - 1 > 0``).

    Each zone's weight is the mean ``w_j - 1`` of its cells: the extra seconds per metre the cost
    map charges inside over the prior ``w = 1``. Rewards (``w_j < 1``) and motion weights have no
    rule kind and are left out.
    """
    if not 0 < share <= 1:
        raise InvalidInput("share", "a fraction in (0, 1]", share)
    delta = np.asarray(w, dtype=np.float64) - 1.0
    if delta.shape != (space.n_cells,):
        raise InvalidInput("w", f"one weight per cell ({space.n_cells})", delta.shape)
    groups = [(c, s) for c, s in moved_groups(space.cost_map, np.maximum(delta, 0.0), share) if s > 0]
    return [
        ProposedRule(cells_polygon(space.cost_map, cells), cells, float(delta[cells].mean()), 1)
        for cells, _ in groups[:limit]
    ]
