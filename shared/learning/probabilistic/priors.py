"""Priors over weights: uniform on a box, on the unit ball or on the unit sphere.

* ``box``: ``w`` uniform in ``[lower, upper]`` (thesis 6.2.1 and 7.3.2; a coordinate with
  ``lower == upper`` is fixed, as the time weight of specification revision);
* ``ball``: ``w`` uniform in ``{w : |w|_2 <= 1}`` (the prior the samplers of Sadigh et al. 2017
  and Biyik et al. 2019 draw their posterior samples in);
* ``sphere``: ``w`` uniform on ``{w : |w|_2 = 1}`` (the simulated users of Biyik et al. 2019 and
  of thesis 7.4: a linear preference only has a direction);
* ``site``: the box prior of a site's rules with each penalty (``0 <= lower < upper``)
  log-uniform over the :data:`DECADES` decades below its bound, ``log10 w_i`` uniform in
  ``[log10 u_i - 3, log10 u_i]``, and every other coordinate uniform: the distribution the
  session pools draw their weights from. On a site a penalty matters at any scale from a
  fraction of a second to the whole horizon per unit of violation; uniform on ``[0, u_i]`` it
  would be above a tenth of ``u_i`` with probability 0.9, so every path breaking a rule would look
  foregone and no sampled strategy would ask about one.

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
PRIORS = ("box", "ball", "sphere")  # the priors a candidate file may name
KINDS = (*PRIORS, "site")
DECADES = 3.0  # a site prior's penalties span [upper 10^-DECADES, upper]
SLACK = 1e-9  # weights this far outside a bound or off the sphere still count as inside


@dataclass(frozen=True, eq=False)
class Prior:
    kind: str
    lower: FloatArray
    upper: FloatArray

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise InvalidInput("prior", "one of " + ", ".join(KINDS), self.kind)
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
    def site(cls, lower: FloatArray, upper: FloatArray) -> Prior:
        """The site prior on ``[lower, upper]``: penalties log-uniform, the rest uniform (module docstring)."""
        return cls("site", np.asarray(lower, dtype=np.float64), np.asarray(upper, dtype=np.float64))

    @property
    def logscale(self) -> npt.NDArray[np.bool_]:
        """The coordinates drawn log-uniform: the penalties of a site prior (none for the others)."""
        if self.kind != "site":
            return np.zeros(self.dim, dtype=bool)
        return np.asarray((self.lower >= 0) & (self.upper > self.lower))

    @property
    def floor(self) -> FloatArray:
        """The least value of each coordinate: ``upper 10^-DECADES`` for a log-uniform one, else ``lower``."""
        return np.where(self.logscale, np.maximum(self.lower, self.upper * 10.0**-DECADES), self.lower)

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
        if self.kind == "site":
            return f"site prior in R^{self.dim}: penalties log-uniform over {DECADES:g} decades below their bound"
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

        Sphere: normalized standard normal vectors; ball: a sphere direction times ``U^(1/D)``;
        site: ``u 10^(-DECADES (1 - U))`` for a penalty.
        """
        if self.kind == "site":
            u = rng.uniform(0.0, 1.0, (n, self.dim))
            out = self.lower + u * (self.upper - self.lower)
            log = self.logscale
            out[:, log] = self.upper[log] * 10.0 ** (-DECADES * (1.0 - u[:, log]))
            return np.asarray(np.clip(out, self.lower, self.upper), dtype=np.float64)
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
        if self.kind in ("box", "site"):
            lo = self.floor * (1.0 - SLACK) if self.kind == "site" else self.lower
            return np.asarray(np.all((w >= lo - SLACK) & (w <= self.upper + SLACK), axis=1))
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
        depends only on the angle between ``w`` and ``w'``. A site prior's penalty steps in its
        logarithm, ``w 10^(step DECADES N(0, 1))``: symmetric in ``log w``, where the prior is
        uniform, so Metropolis-Hastings accepts by the likelihood ratio alone, as on a box.
        """
        s = self.upper - self.lower if self.kind in ("box", "site") else np.ones(self.dim)
        noise = rng.standard_normal(w.shape)
        prop = w + step * s * noise
        if self.kind == "site":
            log = self.logscale
            prop[..., log] = w[..., log] * 10.0 ** (step * DECADES * noise[..., log])
        return self.project(prop) if self.kind == "sphere" else np.asarray(prop, dtype=np.float64)

    def project(self, w: FloatArray) -> FloatArray:
        """The nearest point of the support: clipped to the box, scaled into the ball, normalized onto the sphere."""
        w = np.asarray(w, dtype=np.float64)
        if self.kind in ("box", "site"):
            return np.asarray(np.clip(w, self.floor, self.upper), dtype=np.float64)
        norm = np.linalg.norm(w, axis=-1, keepdims=True)
        if self.kind == "ball":
            return np.asarray(w / np.maximum(norm, 1.0), dtype=np.float64)
        first = np.zeros_like(w)
        first[..., 0] = 1.0  # the zero vector has no direction: e_1 by convention
        return np.asarray(np.where(norm > 1e-12, w / np.maximum(norm, 1e-300), first), dtype=np.float64)

    def start(self, rng: np.random.Generator) -> FloatArray:
        """The first current weight of a session: the upper bound of a box (Algorithm 5, line 1), else a draw."""
        return self.upper.copy() if self.kind in ("box", "site") else self.sample(1, rng)[0]
