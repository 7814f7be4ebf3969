"""The weight update of learning from corrections (thesis eqs. 9.10-9.13).

A correction ``Q`` of a shown path ``P`` means ``c(Q) < c(P)`` under the user's weights
(Assumption 2), written with a margin ``eps`` as the half-space (eq. 9.10)

    (phi(Q) - phi(P)) w + (eta(Q) - eta(P)) u <= -eps.

The update (eq. 9.11) picks, among all ``w >= 0, u >= 1`` in every such half-space, the minimiser of

    g(w, u) = lambda sum_i sum_{j in N(i)} (w_i - w_j)^2 + (1 - lambda) sum_i (w_i - 1)^2
              + sum_l (u_l - 1)^2                                                        (eq. 9.12)

(the double sum runs over ordered neighbour pairs, so each unordered pair counts twice).
``lambda`` in [0, 1) trades generalisation over neighbouring cells against l2 regularisation
towards 1. The QP is built once with cvxpy Parameters (DPP) for a capacity of correction rows
and re-solved; unused rows are ``0 <= 1``. Each row is normalised to unit length. The pinned
solver is OSQP, warm-started from the previous solution and polished (its active-set step makes
the margins exact): on 2,708 weights after 20 corrections it takes about 0.2 s against
Clarabel's 0.4 s (``bench/corrections.py``). A solution that misses a row by more than ``1e-7``
is solved again with Clarabel (interior point, reusing its KKT structure through cvxpy's
``warm_start`` with presolve off), which can also be pinned with ``solver="CLARABEL"``.

The naive baseline (eq. 9.13) doubles the weight of every cell ``P`` passes and ``Q`` does not,
halves that of every cell only ``Q`` passes, and leaves ``u`` alone.

Example (three cells in a row, cell weights only): the row ``-w_1 <= -2`` (``P`` drove one metre
in cell 1, ``Q`` none, and ``Q`` costs ``2 - eps`` more elsewhere). With ``lambda = 0`` only ``w_1`` moves:
``w = (2, 1, 1)``. With ``lambda = 0.5`` the neighbours follow: ``g = (w_1 - w_2)^2 + (w_2 - w_3)^2
+ (1/2) sum (w_i - 1)^2`` at ``w_1 = 2`` gives ``5 w_2 - 2 w_3 = 5`` and ``3 w_3 = 2 w_2 + 1``, so
``w = (2, 17/11, 15/11)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
from cvxpy.atoms.affine.hstack import hstack
from cvxpy.atoms.sum_squares import sum_squares

from shared.errors import InvalidInput

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
SOLVERS = ("CLARABEL", "OSQP")
_OPTIONS: dict[str, dict[str, object]] = {
    "OSQP": {"eps_abs": 1e-7, "eps_rel": 1e-7, "polishing": True, "max_iter": 20000},
    "CLARABEL": {"presolve_enable": False},
}


@dataclass(frozen=True, eq=False)
class QpOptimal:
    w: FloatArray
    u: FloatArray
    value: float


@dataclass(frozen=True)
class QpInfeasible:
    """No ``w >= 0, u >= 1`` satisfies every correction (they contradict each other)."""


@dataclass(frozen=True)
class QpFailed:
    status: str


QpResult = QpOptimal | QpInfeasible | QpFailed


class CorrectionQP:
    """``argmin g(w, u)`` over the correction half-spaces (eqs. 9.11-9.12), re-solved as rows arrive.

    Parameters
    ----------
    n_cells, n_motions:
        ``|M|`` and ``|B|`` (``n_motions = 0`` learns cell weights only, ``u`` stays 1).
    pairs:
        (k, 2) unordered 4-adjacent cell pairs, :meth:`CostMap.neighbour_pairs`.
    lam:
        ``lambda`` in [0, 1).
    """

    def __init__(
        self,
        n_cells: int,
        n_motions: int,
        pairs: IntArray,
        *,
        lam: float = 0.5,
        solver: str = "OSQP",
        capacity: int = 32,
    ) -> None:
        if not 0.0 <= lam < 1.0:
            raise InvalidInput("lambda", "a value in [0, 1) (1 would drive every weight to 0)", lam)
        if solver not in SOLVERS:
            raise InvalidInput("solver", "one of " + ", ".join(SOLVERS), solver)
        if n_cells < 1 or n_motions < 0:
            raise InvalidInput("n_cells", "at least one cell and n_motions >= 0", (n_cells, n_motions))
        p = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        if p.size and (int(p.min()) < 0 or int(p.max()) >= n_cells):
            raise InvalidInput("pairs", f"cell indices in 0..{n_cells - 1}")
        self.n_cells, self.n_motions, self.lam, self.solver = n_cells, n_motions, lam, solver
        k = p.shape[0]
        self._diff = sp.csr_matrix(
            (np.concatenate([np.ones(k), -np.ones(k)]), (np.tile(np.arange(k), 2), p.T.ravel())),
            shape=(max(k, 1), n_cells),
        )
        self._build(capacity)

    @property
    def dim(self) -> int:
        return self.n_cells + self.n_motions

    def _build(self, capacity: int) -> None:
        self.capacity = capacity
        self._w = cp.Variable(self.n_cells)
        self._u = cp.Variable(self.n_motions) if self.n_motions else None
        self._a = cp.Parameter((capacity, self.dim))
        self._b = cp.Parameter(capacity)
        g = 2.0 * self.lam * sum_squares(self._diff @ self._w) + (1.0 - self.lam) * sum_squares(self._w - 1.0)
        x = self._w
        cons = [self._w >= 0.0]
        if self._u is not None:
            g = g + sum_squares(self._u - 1.0)
            x = hstack([self._w, self._u])
            cons.append(self._u >= 1.0)
        cons.append(self._a @ x <= self._b)
        self._problem = cp.Problem(cp.Minimize(g), cons)

    def solve(self, a: FloatArray, b: FloatArray) -> QpResult:
        """``argmin g`` subject to ``a [w, u] <= b``, ``w >= 0``, ``u >= 1``.

        ``a`` is (k, |M| + |B|): one row ``[phi(Q) - phi(P), eta(Q) - eta(P)]`` per correction; ``b``
        is (k,), ``-eps`` for eq. 9.10.
        """
        a = np.atleast_2d(np.asarray(a, dtype=np.float64))
        b = np.asarray(b, dtype=np.float64).ravel()
        if a.shape[1] != self.dim or a.shape[0] != b.shape[0]:
            raise InvalidInput("rows", f"k x {self.dim} rows with k right-hand sides", (a.shape, b.shape))
        rows = a.shape[0]
        if rows > self.capacity:
            self._build(max(2 * self.capacity, rows))
        norms = np.linalg.norm(a, axis=1)
        if bool(((norms == 0) & (b < 0)).any()):  # 0 <= negative: Q has P's features, no weights prefer it
            return QpInfeasible()
        safe = np.where(norms > 0, norms, 1.0)
        a_full = np.zeros((self.capacity, self.dim))
        b_full = np.ones(self.capacity)
        a_full[:rows] = a / safe[:, None]
        b_full[:rows] = np.where(norms > 0, b / safe, 1.0)
        self._a.value, self._b.value = a_full, b_full
        result = self._run(self.solver)
        if self.solver != "CLARABEL" and not self._satisfies(result, a_full[:rows], b_full[:rows]):
            result = self._run("CLARABEL")
        return result

    def _run(self, solver: str) -> QpResult:
        opts = _OPTIONS[solver]
        try:
            self._problem.solve(solver=solver, warm_start=True, **opts)  # type: ignore[no-untyped-call]
        except cp.error.SolverError as exc:
            return QpFailed(f"solver error: {exc}")
        status = self._problem.status
        if status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) and self._w.value is not None:
            w = np.maximum(np.asarray(self._w.value, dtype=np.float64), 0.0)
            u = np.ones(0) if self._u is None else np.maximum(np.asarray(self._u.value, dtype=np.float64), 1.0)
            return QpOptimal(w, u, float(self._problem.value))
        if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            return QpInfeasible()
        return QpFailed(str(status))

    @staticmethod
    def _satisfies(result: QpResult, a: FloatArray, b: FloatArray) -> bool:
        """An optimum whose (clipped) weights meet every normalised row within ``1e-7``; other results stand."""
        if not isinstance(result, QpOptimal):
            return isinstance(result, QpInfeasible)
        x = np.concatenate([result.w, result.u])
        return bool(np.all(a @ x <= b + 1e-7))


def naive_update(w: FloatArray, phi_p: FloatArray, phi_q: FloatArray) -> FloatArray:
    """Eq. 9.13: ``2 w_j`` where only ``P`` passes cell ``j``, ``w_j / 2`` where only ``Q`` does."""
    if not (w.shape == phi_p.shape == phi_q.shape):
        raise InvalidInput("phi", "cell features of P and Q of the cost map's size", (phi_p.shape, phi_q.shape))
    out = w.copy()
    p_only = (phi_p > 0) & (phi_q <= 0)
    q_only = (phi_p <= 0) & (phi_q > 0)
    out[p_only] *= 2.0
    out[q_only] *= 0.5
    return out
