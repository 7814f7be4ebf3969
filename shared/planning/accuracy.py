"""How good a learned weight is: path errors, regret, weight error, alignment, relative reward.

Each metric is computed in this one checked place (thesis and peers):

* path error (eqs. 4.8, 7.4) and regret (eq. 7.7) in one of three forms (:data:`ERROR_FORMS`,
  :func:`relative_error`; :func:`path_error` for two lattice paths);
* weight error (eq. 7.3) ``(1 - m) / 2`` with the alignment ``m = cos(w, w_user)`` of Sadigh et
  al. 2017 and Biyik et al. 2019 (:func:`alignment`);
* relative reward of the peers (:func:`relative_reward`).

Costs are minimized; a reward ``R`` enters as the cost ``c = -R``. A metric refuses what it
cannot compute (an optimum that is not one, a ratio of costs of the wrong sign) with an
``InvalidInput`` naming the candidate and the weight, never a silent wrong number.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput
from shared.planning.task import PlanResult

FloatArray = npt.NDArray[np.float64]


ERROR_FORMS = ("ratio", "reward-ratio", "difference")


def relative_error(
    cost: FloatArray | float,
    best: FloatArray | float,
    form: str = "ratio",
    *,
    candidate: object = None,
    weight: object = None,
) -> FloatArray:
    """Error of a path P under a weight w from ``c = c(P, w)`` and the optimum ``c* = c*(w)``, elementwise.

    ``form`` (each is >= 0, and 0 exactly at the optimum):

    * ``ratio``: ``c / c* - 1`` (eqs. 4.8, 7.4; the regret of eq. 7.7 is this plus 1), for costs;
      needs ``c* > 0``;
    * ``reward-ratio``: ``1 - R / R*`` with ``R = -c`` (thesis 7.4, Driver: its form for rewards);
      needs ``R* > 0``, i.e. ``c* < 0``;
    * ``difference``: ``c - c* = R* - R``, the cost gap (costs and rewards of any sign).

    Refused with ``InvalidInput`` when ``c < c*`` beyond 1e-9 relative (``c*`` is then no
    optimum) or when the form's sign condition fails. ``candidate`` and ``weight`` label the
    entries in that message: an array broadcast like ``cost`` (one label per entry) or one label
    for all; by default the entry's index.
    """
    if form not in ERROR_FORMS:
        raise InvalidInput("form", "one of " + ", ".join(ERROR_FORMS), form)
    c, b = np.broadcast_arrays(np.asarray(cost, dtype=np.float64), np.asarray(best, dtype=np.float64))

    def refuse(bad: npt.NDArray[np.bool_], why: str) -> None:
        k = tuple(int(i) for i in np.unravel_index(int(np.argmax(bad)), bad.shape))
        raise InvalidInput(
            "features",
            f"candidate {_label(candidate, k, c.shape)} under weight {_label(weight, k, c.shape)}: {why}",
            {"cost": float(c[k]), "optimal cost": float(b[k])},
        )

    if (bad := c < b - 1e-9 * np.maximum(np.abs(b), 1.0)).any():
        refuse(bad, "a cost no lower than the optimal cost c*(w) (the optimum over a set holding the candidate)")
    if form == "ratio":
        if (bad := b <= 0).any():
            refuse(bad, "a positive optimal cost c*(w) for the ratio form of eq. 7.4 (else: the difference form)")
        return np.asarray(np.maximum(c / b - 1.0, 0.0), dtype=np.float64)
    if form == "reward-ratio":
        if (bad := b >= 0).any():
            refuse(bad, "a positive optimal reward R*(w) for the reward form 1 - R / R* (else: the difference form)")
        return np.asarray(np.maximum(1.0 - c / b, 0.0), dtype=np.float64)
    return np.asarray(np.maximum(c - b, 0.0), dtype=np.float64)


def _label(label: object, k: tuple[int, ...], shape: tuple[int, ...]) -> object:
    """The label of entry ``k``: its index by default, ``label[k]`` for an array, else ``label`` itself."""
    if label is None:
        return k[0] if len(k) == 1 else k or 0
    if isinstance(label, np.ndarray):
        return np.broadcast_to(label, shape)[k].item()
    return label


def path_cost(phi: FloatArray, travel_time: float, w: FloatArray) -> float:
    """``c(P, w) = phi(P) . w + t(P)`` in seconds (thesis eq. 4.3)."""
    return float(travel_time + np.dot(phi, w))


def path_error(path: PlanResult, optimal: PlanResult, w_user: FloatArray) -> float:
    """``Err_Path = c(P, w_user) / c(P_user, w_user) - 1`` (thesis eqs. 4.8, 7.4); 0 when P is optimal."""
    best = path_cost(optimal.phi, optimal.travel_time, w_user)
    cost = path_cost(path.phi, path.travel_time, w_user)
    return float(relative_error(cost, best, "ratio", candidate="P", weight="w_user"))


def alignment(w: FloatArray, w_user: FloatArray) -> float:
    """``m = w . w_user / (|w| |w_user|)`` in [-1, 1], the cosine of the angle between two weights.

    The weight metric of Sadigh et al. 2017 and Biyik et al. 2019 (1: the same direction).
    """
    nw, nu = float(np.linalg.norm(w)), float(np.linalg.norm(w_user))
    if nw == 0.0 or nu == 0.0:
        raise InvalidInput("w", "non-zero weight vectors (the angle of a zero vector is undefined)")
    return float(np.clip(float(np.dot(w, w_user)) / (nw * nu), -1.0, 1.0))


def weight_error(w: FloatArray, w_user: FloatArray) -> float:
    """``Err_Weight = (1 - w . w_user / (|w| |w_user|)) / 2 = (1 - m) / 2`` in [0, 1] (thesis eq. 7.3)."""
    return 0.5 * (1.0 - alignment(w, w_user))


def relative_reward(features: FloatArray, chosen: int, w_user: FloatArray) -> float:
    """``(R(P) - R_min) / (R* - R_min)`` in [0, 1] for candidate ``chosen`` of a finite set (rows are costs).

    The peers' relative reward (reward-learning-scale-feedback, Wilde et al. 2021): ``R = -c =
    -F . w_user``, ``R*`` the best and ``R_min`` the worst reward of the set; 1 for the user's
    optimum, 0 for the worst candidate. Refused when every candidate earns the same under ``w_user``.
    """
    w = np.asarray(w_user, dtype=np.float64)
    costs = np.asarray(features, dtype=np.float64) @ w
    lo, hi = float(costs.min()), float(costs.max())
    if hi - lo <= 1e-12 * max(abs(hi), abs(lo), 1.0):
        raise InvalidInput("w_user", "a weight under which the candidates' rewards differ", np.round(w, 4).tolist())
    return float(np.clip((hi - costs[chosen]) / (hi - lo), 0.0, 1.0))
