"""What one answer teaches about the weights (thesis eqs. 4.5 and 5.2).

The operator compares paths ``P^i`` and ``P^j`` with violation vectors ``phi`` and travel
times ``t``; under the deterministic user model of thesis 4.2.3:

* ``P^i`` preferred: ``(phi^i - phi^j) w <= t^j - t^i - eps`` (eq. 4.5; ``eps = 0`` is eq. 5.2);
* "about the same": the hyperplane pair ``(phi^i - phi^j) w <= t^j - t^i`` and
  ``(phi^j - phi^i) w <= t^i - t^j``.

Example (thesis Example 2, Fig. 4.3): ``phi^2 = [1, 0], t^2 = 6`` preferred over
``phi^1 = [1, 1], t^1 = 4`` gives ``[0, -1] w <= -2``, i.e. ``w_2 >= 2``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.planning.task import PlanResult

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class HalfSpaces:
    """Rows of ``A w <= b``."""

    a: FloatArray  # (k, d)
    b: FloatArray  # (k,)

    def contains(self, w: npt.ArrayLike, tol: float = 1e-9) -> bool:
        """Whether ``w`` satisfies every row: ``A w <= b + tol`` (``tol`` in the rows' units, seconds)."""
        return bool(np.all(self.a @ np.asarray(w, dtype=np.float64) <= self.b + tol))


def _check(phi_i: npt.ArrayLike, phi_j: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    pi, pj = np.asarray(phi_i, dtype=np.float64), np.asarray(phi_j, dtype=np.float64)
    if pi.ndim != 1 or pi.shape != pj.shape:
        raise InvalidInput("phi", "two violation vectors of equal length", (pi.shape, pj.shape))
    return pi, pj


def preference(
    phi_pref: npt.ArrayLike, t_pref: float, phi_other: npt.ArrayLike, t_other: float, eps: float = 0.0
) -> HalfSpaces:
    """``(phi_pref - phi_other) w <= t_other - t_pref - eps``: the preferred path costs less (eq. 4.5)."""
    pi, pj = _check(phi_pref, phi_other)
    if eps < 0:
        raise InvalidInput("eps", "a margin >= 0 seconds", eps)
    return HalfSpaces((pi - pj)[None, :], np.array([t_other - t_pref - eps]))


def indifference(phi_i: npt.ArrayLike, t_i: float, phi_j: npt.ArrayLike, t_j: float) -> HalfSpaces:
    """Both inequalities of eq. 4.5 for ``u_i = u_j``: the two paths cost the same."""
    pi, pj = _check(phi_i, phi_j)
    return HalfSpaces(np.vstack([pi - pj, pj - pi]), np.array([t_j - t_i, t_i - t_j]))


def choice_rows(a: PlanResult, b: PlanResult, choice: str, eps: float) -> HalfSpaces:
    """The half-space(s) of eq. 4.5 of a choice: the chosen path cheaper by ``eps`` s, or a tie both ways."""
    if choice == "a":
        return preference(a.phi, a.travel_time, b.phi, b.travel_time, eps)
    if choice == "b":
        return preference(b.phi, b.travel_time, a.phi, a.travel_time, eps)
    return indifference(a.phi, a.travel_time, b.phi, b.travel_time)


def correction_rows(q: PlanResult, shown: Sequence[PlanResult], eps: float) -> HalfSpaces:
    """``Q`` over each shown path ``P``: ``(phi(Q) - phi(P)) w <= t(P) - t(Q) - eps`` (eq. 4.5, 10.2)."""
    rows = [preference(q.phi, q.travel_time, p.phi, p.travel_time, eps) for p in shown]
    return HalfSpaces(np.vstack([h.a for h in rows]), np.concatenate([h.b for h in rows]))
