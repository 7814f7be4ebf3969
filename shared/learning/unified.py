"""All feedback counts: choices, corrections and specification edits in one session (thesis 10.2).

Feedback is kept as *paths* (their edges), never as feature vectors, so that it stays valid when
the specification changes: after rules are added, removed or edited, every path shown so far is
re-evaluated under the new feature matrix and the feasible set is rebuilt from all of it.

* a choice of ``P^A`` over ``P^B`` is one comparison, "about the same" a tied one (eq. 4.5);
* a correction ``Q`` of a query ``(P^A, P^B)`` (or of one shown path ``P``) says ``Q`` is better
  than each shown path: two comparisons, ``Q`` over ``P^A`` and ``Q`` over ``P^B`` (10.2). The
  deterministic learner turns each into a half-space of eq. 4.5; a probabilistic learner gives
  each its likelihood term ``p^QA``, ``p^QB`` (eqs. 6.2, 7.6).

:func:`feasible_set` is that rebuild, a pure function of the feedback and the features;
:class:`FeedbackLog` keeps it incrementally and rebuilds on :meth:`FeedbackLog.modified`.
:func:`correct` (:func:`shared.learning.session.correct`) applies a correction to a session's
state (every strategy then treats ``Q`` as the task's best path, shown and approved).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.learning.comparisons import Comparison, half_spaces, preference_rows
from shared.learning.feedback import HalfSpaces
from shared.learning.session import correct
from shared.rules.features import FeatureMatrix

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
__all__ = [
    "ChoiceFeedback",
    "Comparison",
    "CorrectionFeedback",
    "FeedbackLog",
    "comparisons",
    "correct",
    "feasible_set",
    "half_spaces",
    "path_features",
    "preference_rows",
]


@dataclass(frozen=True, eq=False)
class ChoiceFeedback:
    """The operator compared paths ``a`` and ``b`` (edge ids) and answered ``a``, ``b`` or ``same``."""

    a: IntArray
    b: IntArray
    choice: str

    def __post_init__(self) -> None:
        if self.choice not in ("a", "b", "same"):
            raise InvalidInput("choice", "one of a, b, same", self.choice)


@dataclass(frozen=True, eq=False)
class CorrectionFeedback:
    """The operator replaced the shown paths (one or both of a query) by ``correction``."""

    correction: IntArray
    shown: tuple[IntArray, ...]

    def __post_init__(self) -> None:
        if not self.shown:
            raise InvalidInput("shown", "at least one shown path the correction improves on")


Feedback = ChoiceFeedback | CorrectionFeedback


def path_features(features: FeatureMatrix, duration: FloatArray, edges: IntArray) -> tuple[FloatArray, float]:
    """``phi(P) = sum_{e in P} Phi[e]`` and ``t(P) = sum_{e in P} t(e)`` of a path given by its edges."""
    e = np.asarray(edges, dtype=np.int64)
    if e.size and (int(e.min()) < 0 or int(e.max()) >= features.phi.shape[0]):
        raise InvalidInput("edges", f"edge ids of the graph (0..{features.phi.shape[0] - 1})")
    phi = np.asarray(features.phi[e].sum(axis=0), dtype=np.float64).ravel()
    return phi, float(duration[e].sum())


def comparisons(items: Sequence[Feedback], features: FeatureMatrix, duration: FloatArray) -> list[Comparison]:
    """Every pairwise statement the feedback makes, with features under ``features``."""
    out: list[Comparison] = []

    def f(edges: IntArray) -> tuple[FloatArray, float]:
        return path_features(features, duration, edges)

    for item in items:
        if isinstance(item, ChoiceFeedback):
            (pa, ta), (pb, tb) = f(item.a), f(item.b)
            if item.choice == "b":
                out.append(Comparison(pb, tb, pa, ta))
            else:
                out.append(Comparison(pa, ta, pb, tb, tied=item.choice == "same"))
        else:
            pq, tq = f(item.correction)
            out += [Comparison(pq, tq, *f(s)) for s in item.shown]
    return out


def feasible_set(items: Sequence[Feedback], features: FeatureMatrix, duration: FloatArray, eps: float) -> HalfSpaces:
    """The learned rows ``A w <= b`` of ``F`` (eq. 5.3) from all feedback, under ``features``."""
    return half_spaces(comparisons(items, features, duration), features.dim, eps)


@dataclass(frozen=True, eq=False)
class FeedbackLog:
    """Feedback so far and its half-spaces under the current features, kept up to date per item."""

    features: FeatureMatrix
    duration: FloatArray
    eps: float
    items: tuple[Feedback, ...] = ()
    feasible: HalfSpaces | None = None

    def rows(self) -> HalfSpaces:
        return self.feasible if self.feasible is not None else HalfSpaces(np.zeros((0, self.features.dim)), np.zeros(0))

    def add(self, item: Feedback) -> FeedbackLog:
        """One more answer: its rows are appended (nothing earlier is recomputed)."""
        new = feasible_set([item], self.features, self.duration, self.eps)
        old = self.rows()
        rows = HalfSpaces(np.vstack([old.a, new.a]), np.concatenate([old.b, new.b]))
        return replace(self, items=(*self.items, item), feasible=rows)

    def modified(self, features: FeatureMatrix) -> FeedbackLog:
        """The specification changed: every path is re-evaluated and ``F`` rebuilt; no answer is lost."""
        if features.phi.shape[0] != self.features.phi.shape[0]:
            raise InvalidInput("features", f"a feature matrix of the same graph ({self.features.phi.shape[0]} edges)")
        return replace(self, features=features, feasible=feasible_set(self.items, features, self.duration, self.eps))
