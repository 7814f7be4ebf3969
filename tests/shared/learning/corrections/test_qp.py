"""The QP of eqs. 9.11-9.12 against hand-solved cases, and the naive update of eq. 9.13."""

from __future__ import annotations

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.learning.corrections.qp import CorrectionQP, QpInfeasible, QpOptimal, naive_update

ROW = np.array([[0, 1], [1, 2]])  # three cells in a row


@pytest.mark.parametrize("solver", ["OSQP", "CLARABEL"])
def test_three_cells_hand_solved(solver: str) -> None:
    """``-w_1 <= -2``: lambda 0 moves only w_1; lambda 0.5 gives w = (2, 17/11, 15/11) (module docstring)."""
    a, b = np.array([[-1.0, 0.0, 0.0]]), np.array([-2.0])
    r0 = CorrectionQP(3, 0, ROW, lam=0.0, solver=solver).solve(a, b)
    r5 = CorrectionQP(3, 0, ROW, lam=0.5, solver=solver).solve(a, b)
    assert isinstance(r0, QpOptimal) and isinstance(r5, QpOptimal)
    np.testing.assert_allclose(r0.w, [2.0, 1.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(r5.w, [2.0, 17 / 11, 15 / 11], atol=1e-6)
    assert r0.value == pytest.approx(1.0, abs=1e-6)  # (1 - lambda) (2 - 1)^2


@pytest.mark.parametrize("solver", ["OSQP", "CLARABEL"])
def test_motion_weight_stops_at_one(solver: str) -> None:
    """One cell, one primitive, lambda 0: ``u - w <= -eps``. Projecting (1, 1) onto the half-space gives
    ``u = 1 - eps/2 < 1``; the bound ``u >= 1`` makes the cell carry it all: ``w = 1 + eps, u = 1``."""
    eps = 0.4
    r = CorrectionQP(1, 1, np.zeros((0, 2), dtype=np.int64), lam=0.0, solver=solver).solve(
        np.array([[-1.0, 1.0]]), np.array([-eps])
    )
    assert isinstance(r, QpOptimal)
    np.testing.assert_allclose([r.w[0], r.u[0]], [1 + eps, 1.0], atol=1e-6)


def test_rows_beyond_the_capacity_and_contradictions() -> None:
    qp = CorrectionQP(3, 0, ROW, lam=0.5, capacity=2)
    a = np.array([[-1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])
    r = qp.solve(a, np.array([-2.0, -3.0, -2.0]))  # three rows into a QP built for two
    assert isinstance(r, QpOptimal) and np.all(r.w >= [2, 3, 2] - np.array(1e-6))
    # w_1 >= 2 and w_1 <= 1 cannot both hold
    assert isinstance(qp.solve(np.array([[-1.0, 0, 0], [1.0, 0, 0]]), np.array([-2.0, 1.0])), QpInfeasible)
    # Q with P's features cannot be cheaper
    assert isinstance(qp.solve(np.zeros((1, 3)), np.array([-0.01])), QpInfeasible)


def test_bad_input_is_named() -> None:
    with pytest.raises(InvalidInput, match="lambda"):
        CorrectionQP(3, 0, ROW, lam=1.0)
    with pytest.raises(InvalidInput, match="pairs"):
        CorrectionQP(2, 0, ROW)
    with pytest.raises(InvalidInput, match="rows"):
        CorrectionQP(3, 0, ROW).solve(np.zeros((1, 2)), np.zeros(1))


def test_naive_update_doubles_and_halves() -> None:
    w = np.array([1.0, 2.0, 1.0, 4.0])
    phi_p, phi_q = np.array([1.0, 1.0, 0.0, 0.0]), np.array([0.0, 1.0, 1.0, 0.0])
    np.testing.assert_allclose(naive_update(w, phi_p, phi_q), [2.0, 2.0, 0.5, 4.0])
