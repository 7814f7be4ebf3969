"""The feasible set and its linear programs (thesis 4.5, 5.2-5.3).

``F = {w : l <= w <= u, A w <= b}`` (eq. 5.3). Every policy asks the same question: minimise
``c . w`` over ``F``. One cvxpy problem is built per row capacity with Parameters (DPP) and
re-solved; variables are scaled to ``z = w / s`` with ``s_i = max(|l_i|, |u_i|, 1)`` and each
learned row normalised, so that bounds of 10^6 s and answers of a few seconds condition the
same problem. Every solver status maps to a typed result.
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput

FloatArray = npt.NDArray[np.float64]
SOLVER = "CLARABEL"


@dataclass(frozen=True, eq=False)
class LpOptimal:
    w: FloatArray
    value: float


@dataclass(frozen=True)
class LpInfeasible:
    """F is empty: the answers contradict each other (or the bounds)."""


@dataclass(frozen=True)
class LpFailed:
    status: str


LpResult = LpOptimal | LpInfeasible | LpFailed


class FeasibleSetLP:
    """``min c . w`` over ``F`` for changing ``c`` and learned rows; rebuilt only when rows outgrow it."""

    def __init__(self, lower: FloatArray, upper: FloatArray, capacity: int = 32) -> None:
        if lower.shape != upper.shape or lower.ndim != 1 or bool((lower > upper).any()):
            raise InvalidInput("bounds", "lower <= upper, one pair per constraint")
        self.lower, self.upper = lower.astype(np.float64), upper.astype(np.float64)
        self.scale = np.maximum(np.maximum(np.abs(lower), np.abs(upper)), 1.0)
        self.dim = int(lower.shape[0])
        self._build(capacity)

    def _build(self, capacity: int) -> None:
        d = self.dim
        self.capacity = capacity
        self._z = cp.Variable(d)
        self._c = cp.Parameter(d)
        self._a = cp.Parameter((capacity, d))
        self._b = cp.Parameter(capacity)
        lo, hi = self.lower / self.scale, self.upper / self.scale
        cons = [self._a @ self._z <= self._b, self._z >= lo, self._z <= hi]
        self._problem = cp.Problem(cp.Minimize(self._c @ self._z), cons)

    def solve(self, c: FloatArray, a: FloatArray, b: FloatArray) -> LpResult:
        """``argmin c . w`` subject to the bounds and ``a w <= b``."""
        rows = a.shape[0]
        if rows > self.capacity:
            self._build(max(2 * self.capacity, rows))
        a_scaled = a * self.scale[None, :]
        norms = np.maximum(np.linalg.norm(a_scaled, axis=1), 1e-12)
        a_full = np.zeros((self.capacity, self.dim))
        b_full = np.ones(self.capacity)  # unused rows: 0 . z <= 1
        a_full[:rows] = a_scaled / norms[:, None]
        b_full[:rows] = b / norms
        c_scaled = c * self.scale
        self._c.value = c_scaled / max(float(np.abs(c_scaled).max()), 1e-12)
        self._a.value = a_full
        self._b.value = b_full
        try:
            self._problem.solve(solver=SOLVER)  # type: ignore[no-untyped-call]
        except cp.error.SolverError as exc:
            return LpFailed(f"solver error: {exc}")
        status = self._problem.status
        if status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) and self._z.value is not None:
            w = np.clip(np.asarray(self._z.value, dtype=np.float64) * self.scale, self.lower, self.upper)
            return LpOptimal(w, float(c @ w))
        if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            return LpInfeasible()
        return LpFailed(str(status))

    def is_empty(self, a: FloatArray, b: FloatArray) -> bool:
        return isinstance(self.solve(np.zeros(self.dim), a, b), LpInfeasible)

    def intervals(self, a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``[min w_i, max w_i]`` over F for every i (2d LPs): what the answers pinned down."""
        lo, hi = self.lower.copy(), self.upper.copy()
        for i in range(self.dim):
            e = np.zeros(self.dim)
            e[i] = 1.0
            for sign, out in ((1.0, lo), (-1.0, hi)):
                r = self.solve(sign * e, a, b)
                if isinstance(r, LpOptimal):
                    out[i] = r.w[i]
        return lo, hi
