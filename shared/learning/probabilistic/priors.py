"""Priors over weights: uniform on a box, on the unit ball or on the unit sphere.

* ``box``: ``w`` uniform in ``[lower, upper]`` (thesis 6.2.1 and 7.3.2; a coordinate with
  ``lower == upper`` is fixed, as the time weight of specification revision);
* ``ball``: ``w`` uniform in ``{w : |w|_2 <= 1}`` (the prior the samplers of Sadigh et al. 2017
  and Biyik et al. 2019 draw their posterior samples in);
* ``sphere``: ``w`` uniform on ``{w : |w|_2 = 1}`` (the simulated users of Biyik et al. 2019 and
  of thesis 7.4: a linear preference only has a direction).

A prior draws uniform samples, says which weights lie in it, refuses those that do not (naming
the row), makes symmetric random-walk proposals for Metropolis-Hastings and projects a weight
onto itself. ``lower``/``upper`` are the bounds of a box prior and the bounding box
``[-1, 1]^D`` of the ball and the sphere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
PRIORS = ("box", "ball", "sphere")
SLACK = 1e-9  # weights this far outside a bound or off the sphere still count as inside


@dataclass(frozen=True, eq=False)
class Prior:
    kind: str
    lower: FloatArray
    upper: FloatArray

    def __post_init__(self) -> None:
        if self.kind not in PRIORS:
            raise InvalidInput("prior", "one of " + ", ".join(PRIORS), self.kind)
        if self.lower.shape != self.upper.shape or self.lower.ndim != 1 or not self.lower.size:
            raise InvalidInput(
                "lower", "two bound vectors of the same length D >= 1", (self.lower.shape, self.upper.shape)
            )
        if (self.lower > self.upper).any():
            raise InvalidInput("lower", "lower <= upper in every coordinate")

    @classmethod
    def box(cls, lower: FloatArray, upper: FloatArray) -> Prior:
        return cls("box", np.asarray(lower, dtype=np.float64), np.asarray(upper, dtype=np.float64))

    @classmethod
    def named(cls, kind: str, lower: FloatArray, upper: FloatArray) -> Prior:
        """A box on ``[lower, upper]``, or the unit ball or sphere in the same dimension (bounds unused)."""
        if kind == "box":
            return cls.box(lower, upper)
        d = np.asarray(lower).size
        return cls(kind, np.full(d, -1.0), np.full(d, 1.0))

    @property
    def dim(self) -> int:
        return int(self.lower.size)

    def describe(self) -> str:
        if self.kind != "box":
            return f"uniform on the unit {self.kind} in R^{self.dim}"
        runs: list[tuple[float, float, int]] = []  # consecutive equal intervals: (low, high, count)
        for a, b in zip(self.lower.tolist(), self.upper.tolist(), strict=True):
            if runs and runs[-1][:2] == (a, b):
                runs[-1] = (a, b, runs[-1][2] + 1)
            else:
                runs.append((a, b, 1))
        parts = [f"[{a:g}, {b:g}]" + (f"^{n}" if n != 1 else "") for a, b, n in runs]
        return "uniform box " + " x ".join(parts)

    def sample(self, n: int, rng: np.random.Generator) -> FloatArray:
        """``n`` uniform draws (n x D).

        Sphere: normalized standard normal vectors; ball: a sphere direction times ``U^(1/D)``.
        """
        if self.kind == "box":
            return np.asarray(rng.uniform(self.lower, self.upper, (n, self.dim)), dtype=np.float64)
        g = rng.standard_normal((n, self.dim))
        direction = g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-300)
        if self.kind == "sphere":
            return np.asarray(direction, dtype=np.float64)
        return np.asarray(direction * rng.random((n, 1)) ** (1.0 / self.dim), dtype=np.float64)

    def inside(self, w: FloatArray) -> BoolArray:
        """For each row of ``w`` (k x D): whether it lies in the prior's support (within 1e-9)."""
        w = np.atleast_2d(np.asarray(w, dtype=np.float64))
        if self.kind == "box":
            return np.asarray(np.all((w >= self.lower - SLACK) & (w <= self.upper + SLACK), axis=1))
        norm = np.linalg.norm(w, axis=1)
        if self.kind == "ball":
            return np.asarray(norm <= 1.0 + SLACK)
        return np.asarray(np.abs(norm - 1.0) <= 1e-6)

    def check(self, w: FloatArray, field: str = "weights") -> FloatArray:
        """``w`` (k x D) when every row lies in the prior; else ``InvalidInput`` naming the first row outside."""
        w = np.atleast_2d(np.asarray(w, dtype=np.float64))
        if w.shape[1] != self.dim:
            raise InvalidInput(field, f"weights of dimension {self.dim}", w.shape)
        bad = np.nonzero(~self.inside(w))[0]
        if bad.size:
            i = int(bad[0])
            raise InvalidInput(
                f"{field}[{i}]", f"a weight inside the prior ({self.describe()})", np.round(w[i], 4).tolist()
            )
        return w

    def propose(self, w: FloatArray, step: float, rng: np.random.Generator) -> FloatArray:
        """A symmetric random-walk proposal per row: ``w + step s N(0, I)``, on the sphere renormalized.

        ``s`` is the box's side per coordinate (0 for a fixed one) or 1, the radius, for the ball
        and the sphere. Renormalizing keeps the proposal symmetric on the sphere: its density
        depends only on the angle between ``w`` and ``w'``.
        """
        s = self.upper - self.lower if self.kind == "box" else np.ones(self.dim)
        prop = w + step * s * rng.standard_normal(w.shape)
        return self.project(prop) if self.kind == "sphere" else np.asarray(prop, dtype=np.float64)

    def project(self, w: FloatArray) -> FloatArray:
        """The nearest point of the support: clipped to the box, scaled into the ball, normalized onto the sphere."""
        w = np.asarray(w, dtype=np.float64)
        if self.kind == "box":
            return np.asarray(np.clip(w, self.lower, self.upper), dtype=np.float64)
        norm = np.linalg.norm(w, axis=-1, keepdims=True)
        if self.kind == "ball":
            return np.asarray(w / np.maximum(norm, 1.0), dtype=np.float64)
        first = np.zeros_like(w)
        first[..., 0] = 1.0  # the zero vector has no direction: e_1 by convention
        return np.asarray(np.where(norm > 1e-12, w / np.maximum(norm, 1e-300), first), dtype=np.float64)

    def start(self, rng: np.random.Generator) -> FloatArray:
        """The first current weight of a session: the upper bound of a box (Algorithm 5, line 1), else a draw."""
        return self.upper.copy() if self.kind == "box" else self.sample(1, rng)[0]
