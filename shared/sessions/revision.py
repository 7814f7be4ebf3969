"""The revised specification a session would write: each rule learned, kept or made soft, in words.

A weight is seconds of cost per unit of its constraint's feature (thesis eq. 4.3; per second of
violation with ``time`` features). What the answers taught about constraint ``i`` depends on
whether any answered pair differed in it: ``phi_i(a) != phi_i(b)``. One that no answer touched
keeps the specification as written (``w0``, thesis 5.2.2: penalties at their bound, rewards at
theirs), whatever a strategy's estimate says, so an accepted session never relaxes a rule nobody
was asked about. A penalty is *soft* when robots may now break it: its weight is below the level
at which breaking one edge's worth outweighs every detour of the session's tasks
(:func:`~shared.learning.session.prior_upper`). A lane's reward is *learned* only when the answers
moved it: its interval over F (:func:`~shared.learning.deterministic.answer_intervals`) no longer
spans its whole bounds; one the answers touched but did not bound is *kept*.
"""

from __future__ import annotations

import numpy as np

from shared.contracts.common import ConstraintInfo
from shared.contracts.revision import ConstraintOutcome, RuleOutcome
from shared.learning.session import SessionState, prior_upper
from shared.sessions.ports import FloatArray

BREAKING = {"enter": "entering it", "speeding": "speeding in it", "against": "driving against its direction"}
"""How a penalty's rule is broken, as the terminal says it (``wording.js: ACTION``)."""


def touched(state: SessionState) -> np.ndarray:
    """Which constraints some answered pair (or a correction and a path it corrected) differed in
    (``|phi_i(a) - phi_i(b)| > 1e-9``)."""
    out = np.zeros(state.config.dim, dtype=bool)
    for _, _, a, b, _ in state.evidence():
        out |= np.abs(a.result.phi - b.result.phi) > 1e-9
    for fix in state.corrections:  # a correction compares Q with each path shown (10.2)
        if fix.explained:
            for shown in fix.shown:
                out |= np.abs(fix.q.result.phi - shown.result.phi) > 1e-9
    return out


def revised_weights(state: SessionState, estimate: FloatArray, initial: FloatArray) -> FloatArray:
    """The estimate where the answers said something, the specification as written elsewhere."""
    return np.where(touched(state), estimate, initial)


BOUNDS_TOL = 1e-6
"""Relative tolerance (of a constraint's bounds' width) within which an interval still spans its bounds."""


def narrowed(interval: list[float] | None, lower: float, upper: float) -> bool:
    """Whether an interval over F (s per unit) is narrower than the bounds ``[lower, upper]``.

    Parameters
    ----------
    interval
        ``[min w_i, max w_i]`` over the answers' feasible set; None when unknown (then it counts as
        narrowed: the caller falls back to whether any answer touched the constraint).
    lower, upper
        The constraint's bounds (thesis 5.2.2), in the same unit.

    Returns
    -------
    bool
        True when either end lies inside the bounds by more than :data:`BOUNDS_TOL` of their width.
    """
    if interval is None:
        return True
    tol = BOUNDS_TOL * max(1.0, upper - lower)
    return bool(interval[0] > lower + tol or interval[1] < upper - tol)


UNIT_WORDS = (
    ("per s", "second", "per second spent breaking it"),
    ("per m", "metre", "per metre driven breaking it"),
    ("", "violating edge", "per lattice edge that breaks it"),
)
"""A weight's unit in words, by its constraint's unit: the unit of its feature, and "per unit of
breaking it" (as ``wording.js: perUnit`` says it). The last row matches every unit."""


def _words_of(c: ConstraintInfo) -> tuple[str, str]:
    return next((word, per) for key, word, per in UNIT_WORDS if key in c.unit)


def _unit_word(c: ConstraintInfo) -> str:
    return _words_of(c)[0]


def _per_breaking(c: ConstraintInfo) -> str:
    return _words_of(c)[1]


def soft_words(c: ConstraintInfo, w: float) -> str:
    """A penalty made soft at weight ``w`` (seconds per unit of its feature): when robots now break it.

    A weight that rounds to 0.0 s says so in words: robots break the rule whenever that saves any time.
    """
    how = BREAKING.get(c.kind, c.kind)
    if round(w, 1) <= 0.0:
        return f"made soft: robots now break it ({how}) whenever that saves any time (0.0 s {_per_breaking(c)})"
    return f"made soft: robots now break it ({how}) when that saves more than {w:.1f} s {_per_breaking(c)}"


def outcomes(
    state: SessionState,
    constraints: list[ConstraintInfo],
    weights: FloatArray,
    *,
    intervals: list[list[float]] | None = None,
    spread: list[float] | None = None,
) -> tuple[list[ConstraintOutcome], list[RuleOutcome]]:
    """Each constraint's status and sentence, and each rule's, for ``weights`` (s per unit)."""
    asked = touched(state)
    hard_from = prior_upper(state)
    cfg = state.config
    out: list[ConstraintOutcome] = []
    for c, w in zip(constraints, weights, strict=True):
        i = c.index
        unit = _unit_word(c)
        if c.sign > 0:
            if not asked[i] and w >= hard_from[i]:
                status, words = "kept hard", "never asked: kept as written; robots avoid it whenever they can"
            elif not asked[i]:  # soft in the version the session started from (an earlier session's)
                status, words = (
                    "kept",
                    "never asked: kept as this version has it; " + soft_words(c, float(w)).removeprefix("made soft: "),
                )
            elif w >= hard_from[i]:
                status = "kept hard"
                how = BREAKING.get(c.kind, c.kind)
                words = f"asked and kept hard: {how} is worth more than any detour of these tasks"
            else:
                status, words = "made soft", soft_words(c, float(w))
        elif not asked[i]:
            status, words = "kept", f"never asked: following the lane keeps its written worth of {-w:.2f} s per {unit}"
        elif not narrowed(None if intervals is None else intervals[i], float(cfg.lower[i]), float(cfg.upper[i])):
            was = float(state.initial[0].weights[i]) if state.initial else float(w)
            if abs(float(w) - was) < 0.005:
                status = "kept"
                words = f"asked, but no answer bounded it: following the lane keeps its worth of {-w:.2f} s per {unit}"
            else:  # no answer bounds it alone, but the revision's point of F moved it with the rules it was asked with
                status = "learned"
                words = (
                    f"learned with the rules it was asked with: following the lane is worth {-w:.2f} s per {unit}"
                    f" (was {-was:.2f}); no answer bounded it alone"
                )
        else:
            status, words = "learned", f"learned: following the lane is worth {-w:.2f} s per {unit} travelled on it"
        shown = None if status == "kept hard" else float(w)  # a hard weight is a bound, not a learned number
        out.append(
            ConstraintOutcome(
                index=i,
                label=c.label,
                rule_id=c.rule_id,
                rule_name=c.rule_name,
                kind=c.kind,
                sign=c.sign,
                unit=c.unit,
                status=status,  # type: ignore[arg-type]
                weight=shown,
                interval=None if intervals is None else [float(x) for x in intervals[i]],
                posterior_std=None if spread is None else float(spread[i]),
                asked=bool(asked[i]),
                words=words,
            )
        )
    return out, _rules(out)


def _rules(items: list[ConstraintOutcome]) -> list[RuleOutcome]:
    """One entry per rule: made soft if any of its constraints was, else learned, else kept."""
    order: dict[str, list[ConstraintOutcome]] = {}
    for o in items:
        order.setdefault(o.rule_id, []).append(o)
    rules = []
    for rule_id, group in order.items():
        statuses = {o.status for o in group}
        status = next(s for s in ("made soft", "learned", "kept hard", "kept") if s in statuses or s == "kept")
        lead = next(o for o in group if o.status == status) if status in statuses else group[0]
        rules.append(
            RuleOutcome(
                rule_id=rule_id,
                rule_name=group[0].rule_name,
                status=status,
                words=lead.words,
                constraints=[o.index for o in group],
            )
        )
    return rules
