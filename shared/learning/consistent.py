"""The feasible set of the answers that count, and the weights it allows (thesis 5.3.2, 5.5.3).

* **Inconsistent answers** (5.5.3): when F is empty the oldest conflicting answers are dropped
  (in answer order) until it is not; the dropped iterations are reported
  (:func:`consistent_rows`).
* **Final weight** (5.3.2): the most conservative weights over F
  (:func:`conservative_weights`), and each weight's interval over F (:func:`answer_intervals`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.learning.feasible import FeasibleSetLP, LpOptimal
from shared.learning.session import SessionState, prior_upper

FloatArray = npt.NDArray[np.float64]


@dataclass
class Effective:
    """The feasible set after recovery: rows kept, and the answers dropped to make it non-empty."""

    a: FloatArray
    b: FloatArray
    dropped: tuple[int, ...] = ()


def consistent_rows(lp: FeasibleSetLP, state: SessionState) -> Effective:
    """Drop the oldest answers that make F empty until it is not (thesis 5.5.3)."""
    active, tags = state.active()
    a, b, rows = active.a, active.b, np.array(tags, dtype=np.int64)
    if not lp.is_empty(a, b):
        return Effective(a, b)
    answers = sorted(set(rows.tolist()))
    newest = answers[-1]
    dropped: list[int] = []
    for it in answers:
        if it == newest:
            break
        dropped.append(it)
        keep = ~np.isin(rows, dropped)
        if not lp.is_empty(a[keep], b[keep]):
            return Effective(a[keep], b[keep], tuple(dropped))
    keep = rows == newest  # only the newest answer left: if it alone contradicts the bounds, drop it too
    if lp.is_empty(a[keep], b[keep]):
        return Effective(a[:0], b[:0], tuple(answers))
    return Effective(a[keep], b[keep], tuple(answers[:-1]))


def conservative_weights(state: SessionState, lp: FeasibleSetLP | None = None) -> FloatArray:
    """The most conservative weights the answers that count allow: ``argmax sum_i s_i w_i / S_i``
    over F (after dropping contradictory answers, 5.5.3), ``s_i`` +1 for a penalty and -1 for a
    reward, ``S_i = max(|l_i|, |u_i|, 1)``: penalties as high and lane rewards as strong as the
    answers permit. Thesis 5.3.2 takes ``argmax 1 . w``, which pushes every reward to 0, so robots
    would stop preferring lanes nobody asked about. With no answer these are ``w0``."""
    cfg = state.config
    lp = lp if lp is not None else FeasibleSetLP(cfg.lower, cfg.upper)
    feasible = consistent_rows(lp, state)
    signs = np.where(cfg.upper > 0, 1.0, -1.0)
    r = lp.solve(-signs / lp.scale, feasible.a, feasible.b)
    return r.w if isinstance(r, LpOptimal) else state.estimate()


def answer_intervals(state: SessionState, lp: FeasibleSetLP | None = None) -> FloatArray:
    """``[min w_i, max w_i]`` over F for every i (2d LPs), a penalty's top clipped where it stops
    mattering (:func:`~shared.learning.session.prior_upper`): what the answers pinned down, in
    seconds per unit of violation. An interval's top at the clip means "at least its bottom"."""
    cfg = state.config
    lp = lp if lp is not None else FeasibleSetLP(cfg.lower, cfg.upper)
    feasible = consistent_rows(lp, state)
    lo, hi = lp.intervals(feasible.a, feasible.b)
    cap = prior_upper(state)
    return np.column_stack([np.minimum(lo, cap), np.minimum(hi, cap)])
