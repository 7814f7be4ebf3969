"""Simulated operators: the users of every experiment and end-to-end test.

A :class:`DeterministicOperator` knows hidden weights ``w_user`` and always prefers the
cheaper path under them (thesis 4.2.3), answering "same" when the costs differ by at most
``tol`` seconds. The weight generators are the users of thesis Table 4.1 and Experiment 2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.learning.session import Query
from shared.planning.accuracy import path_cost

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class DeterministicOperator:
    """An operator who always prefers the cheaper path under hidden weights ``w_user`` (thesis 4.2.3)."""

    w_user: FloatArray
    tol: float = 1e-9

    def answer(self, query: Query) -> str:
        """The answer to a pair query by the costs ``c = phi . w_user + t`` of eq. 4.3 (seconds).

        Parameters
        ----------
        query : Query
            Paths ``a`` (the task's best) and ``b`` (the candidate).

        Returns
        -------
        str
            ``"same"`` when ``|c(a) - c(b)| <= tol`` seconds, else ``"a"`` or ``"b"``, the cheaper.
        """
        ca = path_cost(query.a.result.phi, query.a.result.travel_time, self.w_user)
        cb = path_cost(query.b.result.phi, query.b.result.travel_time, self.w_user)
        if abs(ca - cb) <= self.tol:
            return "same"
        return "a" if ca < cb else "b"


USER_TYPES = {  # thesis Table 4.1: how many constraints a user specifies, and how heavy, as fractions of w_max
    "low-trust": (20, (0.001, 0.05)),  # many constraints with a range of (low) weights
    "moderate": (10, (0.02, 0.3)),  # fewer constraints with moderate or high weights
    "high-trust": (4, (0.3, 1.0)),  # very few constraints, all with high weights
}


def user_type_weights(kind: str, w_max: float, rng: np.random.Generator) -> FloatArray:
    """Hidden weights of a Table 4.1 user, as fractions of ``w_max`` (Lemma 2's bound)."""
    if kind not in USER_TYPES:
        raise InvalidInput("user", "one of " + ", ".join(USER_TYPES), kind)
    n, (lo, hi) = USER_TYPES[kind]
    return np.asarray(rng.uniform(lo, hi, n) * w_max, dtype=np.float64)


def uniform_weights(n: int, lam: float, w_max: float, rng: np.random.Generator) -> FloatArray:
    """Experiment 2: ``w_i ~ U[0, lambda w_max]``."""
    if not 0 < lam <= 1:
        raise InvalidInput("lambda", "0 < lambda <= 1", lam)
    return np.asarray(rng.uniform(0.0, lam * w_max, n), dtype=np.float64)
