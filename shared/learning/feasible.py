"""The feasible set and its linear programs (thesis 4.5, 5.2-5.3).

``F = {w : l <= w <= u, A w <= b}`` (eq. 5.3). Every policy asks the same question: minimise
``c . w`` over ``F``. One HiGHS model (dual simplex, through its own Python API) is kept per
session and changed in place: a new objective, and only the rows answers added since the last
solve. Each solve starts from scratch rather than from the last basis, so that the same rows
and objective always give the same vertex (a replayed session reproduces its estimates exactly,
also where several vertices are optimal). Variables are scaled to ``z = w / s`` with
``s_i = max(|l_i|, |u_i|, 1)`` and each learned row normalised, so that bounds of 10^6 s and
answers of a few seconds condition the same problem. Every solver status maps to a typed result.
(Through a modelling layer the same LP took about 20 ms; solved in place it takes 1-2 ms at 184
constraints, which keeps answers and intervals fast on real sites.)

An LP whose corner of the bounds alone (``w_i = l_i`` where ``c_i >= 0``, ``u_i`` where
``c_i < 0``: the optimum over the box) obeys every learned row is answered with that corner and
not solved: the box contains F, so the corner is optimal over F too (the only optimum when no
``c_i`` is 0). In warehouse sessions two LPs in five are such. Because a solve depends on
``c``, ``A`` and ``b`` alone, the last results are remembered: one answer asks the same LP
several times (whether F is empty, ``argmin 1 . w``, each rule's weights for every task).
"""

from __future__ import annotations

import hashlib
import os
import sys
import threading
from collections import OrderedDict
from dataclasses import dataclass

import highspy
import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput

FloatArray = npt.NDArray[np.float64]
INF = highspy.kHighsInf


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
LP_MEMO_ENTRIES = 64  # solves a session's LP remembers
_banner_once = threading.Lock()
_banner_shown: list[bool] = []  # empty until the library's one banner was swallowed


def _highs() -> highspy.Highs:
    """A silent HiGHS instance (the library writes its banner to stdout once per process: not ours)."""
    with _banner_once:
        if _banner_shown:
            h = highspy.Highs()  # type: ignore[no-untyped-call]
        else:
            sys.stdout.flush()
            saved = os.dup(1)
            try:
                with open(os.devnull, "w") as null:
                    os.dup2(null.fileno(), 1)
                    h = highspy.Highs()  # type: ignore[no-untyped-call]
            finally:
                os.dup2(saved, 1)
                os.close(saved)
            _banner_shown.append(True)
    h.setOptionValue("output_flag", False)
    h.setOptionValue("presolve", "off")  # small LPs re-solved from the last basis: presolve only costs time
    return h


class FeasibleSetLP:
    """``min c . w`` over ``F`` for changing ``c`` and learned rows."""

    def __init__(self, lower: FloatArray, upper: FloatArray) -> None:
        if lower.shape != upper.shape or lower.ndim != 1 or bool((lower > upper).any()):
            raise InvalidInput("bounds", "lower <= upper, one pair per constraint")
        self.lower, self.upper = lower.astype(np.float64), upper.astype(np.float64)
        self.scale = np.maximum(np.maximum(np.abs(lower), np.abs(upper)), 1.0)
        self.dim = int(lower.shape[0])
        self._h = _highs()
        self._h.addVars(self.dim, self.lower / self.scale, self.upper / self.scale)
        self._rows = np.zeros((0, self.dim))
        self._rhs = np.zeros(0)
        self._cols = np.arange(self.dim, dtype=np.int32)
        self._memo: OrderedDict[bytes, LpResult] = OrderedDict()

    def _set_rows(self, a: FloatArray, b: FloatArray) -> None:
        """Make the model's rows ``a z <= b`` (scaled); rows already there stay, so does the basis."""
        a_scaled = a * self.scale[None, :]
        norms = np.maximum(np.linalg.norm(a_scaled, axis=1), 1e-12)
        a_n, b_n = a_scaled / norms[:, None], b / norms
        k = self._rows.shape[0]
        prefix = a_n.shape[0] >= k and np.array_equal(a_n[:k], self._rows) and np.array_equal(b_n[:k], self._rhs)
        if not prefix:
            if k:
                self._h.deleteRows(k, np.arange(k, dtype=np.int32))
            k = 0
        new_a, new_b = a_n[k:], b_n[k:]
        if new_a.shape[0]:
            nz = new_a != 0
            starts = np.concatenate([[0], np.cumsum(nz.sum(axis=1))[:-1]]).astype(np.int32)
            idx = np.nonzero(nz)[1].astype(np.int32)
            self._h.addRows(new_a.shape[0], np.full(new_a.shape[0], -INF), new_b, int(nz.sum()), starts, idx, new_a[nz])
        self._rows, self._rhs = a_n, b_n

    def solve(self, c: FloatArray, a: FloatArray, b: FloatArray) -> LpResult:
        """``argmin c . w`` subject to the bounds and ``a w <= b`` (a repeated LP is not solved again)."""
        cv = np.ascontiguousarray(c, dtype=np.float64)
        av = np.ascontiguousarray(a, dtype=np.float64).reshape(-1, self.dim)
        bv = np.ascontiguousarray(b, dtype=np.float64)
        h = hashlib.blake2b(digest_size=20)
        for part in (cv, av, bv):
            h.update(part.size.to_bytes(8, "little"))
            h.update(part.tobytes())
        key = h.digest()
        known = self._memo.get(key)
        if known is None:
            known = self._memo[key] = self._solve(cv, av, bv)
            while len(self._memo) > LP_MEMO_ENTRIES:
                self._memo.popitem(last=False)
        self._memo.move_to_end(key)
        return LpOptimal(known.w.copy(), known.value) if isinstance(known, LpOptimal) else known

    def _solve(self, c: FloatArray, a: FloatArray, b: FloatArray) -> LpResult:
        corner = np.where(c < 0, self.upper, self.lower)  # argmin c . w over the bounds alone
        if bool(np.isfinite(corner).all()) and (a.shape[0] == 0 or bool((a @ corner <= b).all())):
            return LpOptimal(corner, float(np.dot(c, corner)))  # it obeys every row: optimal over F too
        self._set_rows(a, b)
        c_scaled = c * self.scale
        self._h.changeColsCost(self.dim, self._cols, c_scaled / max(float(np.abs(c_scaled).max()), 1e-12))
        self._h.clearSolver()  # from scratch: the same rows and objective give the same vertex, whatever came before
        self._h.run()
        status = self._h.getModelStatus()
        if status == highspy.HighsModelStatus.kOptimal:
            z = np.asarray(self._h.getSolution().col_value, dtype=np.float64)
            w = np.clip(z * self.scale, self.lower, self.upper)
            return LpOptimal(w, float(np.dot(c, w)))
        if status == highspy.HighsModelStatus.kInfeasible:
            return LpInfeasible()
        return LpFailed(self._h.modelStatusToString(status))

    def is_empty(self, a: FloatArray, b: FloatArray) -> bool:
        """Whether F is empty; asks ``argmin 1 . w`` (which a strategy asks next anyway, remembered)."""
        return isinstance(self.solve(np.ones(self.dim), a, b), LpInfeasible)

    def interval(self, i: int, a: FloatArray, b: FloatArray) -> tuple[float, float]:
        """``[min w_i, max w_i]`` over F (two LPs; an end whose LP fails is the bound)."""
        e = np.zeros(self.dim)
        e[i] = 1.0
        ends = []
        for sign, bound in ((1.0, self.lower[i]), (-1.0, self.upper[i])):
            r = self.solve(sign * e, a, b)
            ends.append(float(r.w[i]) if isinstance(r, LpOptimal) else float(bound))
        return ends[0], ends[1]

    def intervals(self, a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``[min w_i, max w_i]`` over F for every i (2d LPs): what the answers pinned down."""
        ends = np.array([self.interval(i, a, b) for i in range(self.dim)], dtype=np.float64).reshape(-1, 2)
        return ends[:, 0].copy(), ends[:, 1].copy()
