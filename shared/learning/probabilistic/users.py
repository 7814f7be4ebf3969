"""Simulated users (seeded through the caller's Generator): who prefers which of two paths.

* ``deterministic``: the path of lower cost ``c = phi . w_user`` (eq. 7.5; a tie goes to the first);
* ``accuracy``: that path with probability p, the other with 1 - p (eqs. 6.2, 7.6);
* ``boltzmann``: ``P(P over Q) = 1 / (1 + exp(beta (c(P) - c(Q))))`` (eq. 7.14 for costs:
  the thesis writes it for rewards, ``e^c`` on top; with costs the lower one is likelier).

Their hidden weights (:class:`HiddenWeights`) are drawn from the weight prior or taken from a list.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.learning.probabilistic.priors import Prior

FloatArray = npt.NDArray[np.float64]
USER_MODELS = ("deterministic", "accuracy", "boltzmann")


@dataclass(frozen=True, eq=False)
class SimulatedUser:
    weights: FloatArray  # w_user (D,)
    model: str = "deterministic"
    p: float = 1.0
    beta: float = 1.0

    def __post_init__(self) -> None:
        if self.model not in USER_MODELS:
            raise InvalidInput("user", "one of " + ", ".join(USER_MODELS), self.model)
        if self.model == "accuracy" and not 0.5 < self.p <= 1.0:
            raise InvalidInput("p", "an accuracy in (0.5, 1]", self.p)
        if self.model == "boltzmann" and not self.beta > 0:
            raise InvalidInput("beta", "a positive scale", self.beta)

    def cost(self, features: FloatArray) -> FloatArray:
        """The user's cost ``c = phi . w_user`` of each feature row (the user model of eq. 7.5).

        Parameters
        ----------
        features : array (D,) or (k, D)
            Path features ``phi``; with a time coordinate, the costs are in seconds.

        Returns
        -------
        array () or (k,)
            ``features @ w_user``.
        """
        return np.asarray(features, dtype=np.float64) @ self.weights

    def prob_first(self, fa: FloatArray, fb: FloatArray) -> float:
        """``P(user prefers a over b)`` for paths of features ``fa`` and ``fb`` under the user's model.

        With ``c_a = fa . w_user`` and ``c_b = fb . w_user``:

        * ``deterministic`` (eq. 7.5): 1 if ``c_a <= c_b``, else 0 (a tie goes to ``a``);
        * ``accuracy`` (eqs. 6.2, 7.6): ``p`` if ``c_a <= c_b``, else ``1 - p``;
        * ``boltzmann`` (eq. 7.14 for costs): ``1 / (1 + exp(beta (c_a - c_b)))``, ``beta`` per
          unit of cost (the exponent clipped to +-700 so that it cannot overflow).

        Parameters
        ----------
        fa, fb : array (D,)
            Features of the two paths.

        Returns
        -------
        float
            A probability in [0, 1].
        """
        ca, cb = float(self.cost(fa)), float(self.cost(fb))
        if self.model == "boltzmann":
            z = np.clip(self.beta * (ca - cb), -700.0, 700.0)
            return float(1.0 / (1.0 + np.exp(z)))
        right = 1.0 if ca <= cb else 0.0
        return right if self.model == "deterministic" else self.p * right + (1.0 - self.p) * (1.0 - right)

    def prob_correct(self, fa: FloatArray, fb: FloatArray) -> float:
        """Probability of choosing the truly cheaper path (thesis 7.4.2)."""
        pa = self.prob_first(fa, fb)
        return pa if float(self.cost(fa)) <= float(self.cost(fb)) else 1.0 - pa

    def prefers_first(self, fa: FloatArray, fb: FloatArray, rng: np.random.Generator) -> bool:
        """One simulated answer: True ("a over b") with probability :meth:`prob_first`, drawn from ``rng``."""
        return bool(rng.random() < self.prob_first(fa, fb))


@dataclass(frozen=True, eq=False)
class HiddenWeights:
    """Where simulated users' hidden weights come from: prior draws, or a list (given, or a file's ``weights``).

    Trial t of a listed source gets row ``t mod K``; every row must lie in the prior (a row
    outside is refused with its index, field ``users[i]``).
    """

    prior: Prior
    listed: FloatArray | None = None

    def __post_init__(self) -> None:
        if self.listed is not None:
            if self.listed.ndim != 2 or self.listed.shape[0] < 1:
                raise InvalidInput("users", f"a K x {self.prior.dim} list of weights", self.listed.shape)
            self.prior.check(self.listed, "users")

    def describe(self) -> str:
        if self.listed is None:
            return f"drawn from the prior ({self.prior.describe()})"
        return f"{self.listed.shape[0]} listed weights, one per trial in turn"

    def draw(self, trial: int, rng: np.random.Generator) -> FloatArray:
        if self.listed is None:
            return np.asarray(self.prior.sample(1, rng)[0], dtype=np.float64)
        return np.asarray(self.listed[trial % self.listed.shape[0]], dtype=np.float64)
