"""Pairwise statements of an operator's feedback, and what each teaches (eq. 4.5, 10.2).

A choice of ``P^A`` over ``P^B`` is one :class:`Comparison`, "about the same" a tied one, and a
correction ``Q`` of shown paths one comparison per shown path (``Q`` over each). Each becomes a
half-space of the feasible set (deterministic learners, eq. 4.5) or a likelihood term
(probabilistic ones, eqs. 6.2, 7.6). The features are whatever the caller evaluated the paths
under, so the same feedback serves any specification.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.learning.feedback import HalfSpaces, indifference, preference

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Comparison:
    """``better`` costs less than ``other`` (or the same, ``tied``): features ``phi`` and times ``t`` in s."""

    better_phi: FloatArray
    better_t: float
    other_phi: FloatArray
    other_t: float
    tied: bool = False


def half_spaces(items: Sequence[Comparison], dim: int, eps: float) -> HalfSpaces:
    """Eq. 4.5 for each comparison: ``(phi_better - phi_other) w <= t_other - t_better - eps``, ties both ways."""
    rows = [
        indifference(c.better_phi, c.better_t, c.other_phi, c.other_t)
        if c.tied
        else preference(c.better_phi, c.better_t, c.other_phi, c.other_t, eps)
        for c in items
    ]
    if not rows:
        return HalfSpaces(np.zeros((0, dim)), np.zeros(0))
    return HalfSpaces(np.vstack([r.a for r in rows]), np.concatenate([r.b for r in rows]))


def preference_rows(items: Sequence[Comparison]) -> FloatArray:
    """``h_k = [phi_better - phi_other, t_better - t_other]`` per untied comparison, for the posteriors
    of ``shared/learning/probabilistic`` (weights ``[w, 1]``): each row is one likelihood term, so a
    correction brings ``p^QA`` and ``p^QB`` (eqs. 6.2, 7.6); a tie teaches these models nothing."""
    rows = [np.append(c.better_phi - c.other_phi, c.better_t - c.other_t) for c in items if not c.tied]
    if not rows:
        dim = items[0].better_phi.size + 1 if items else 0
        return np.zeros((0, dim))
    return np.vstack(rows)
