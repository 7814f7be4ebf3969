"""Differences between two specification versions: rules added, removed and changed (by id),
and the learned weights that changed (by constraint label); the learned weights a new version
keeps from the version it was edited from."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

from shared.rules.constraints import constraints_of
from shared.rules.geojson import rule_to_feature
from shared.rules.model import Rule, Spec


@dataclass(frozen=True)
class WeightDelta:
    """A constraint whose weight differs: ``old``/``new`` in seconds per unit of its feature,
    ``None`` where the version has no learned weight for it (its initial weight applies)."""

    label: str
    rule_id: str
    rule_name: str
    old: float | None
    new: float | None


@dataclass(frozen=True)
class SpecDiff:
    added: tuple[str, ...]
    removed: tuple[str, ...]
    changed: tuple[str, ...]
    weights: tuple[WeightDelta, ...] = ()

    @property
    def empty(self) -> bool:
        return not (self.added or self.removed or self.changed or self.weights)


def _weights_by_label(spec: Spec, weights: Sequence[float | None] | None) -> dict[str, tuple[str, str, float | None]]:
    """Each constraint's label -> (rule id, rule name, weight or None: not learned)."""
    names = {r.rule_id: r.name for r in spec.rules}
    cons = constraints_of(spec)
    if weights is not None and len(weights) != len(cons):
        weights = None  # weights of another constraint table cannot be matched by label
    out: dict[str, tuple[str, str, float | None]] = {}
    for c in cons:
        w = None if weights is None else weights[c.index]
        out[c.label] = (c.rule_id, names.get(c.rule_id, ""), None if w is None else float(w))
    return out


def _meaning(rule: Rule) -> dict[str, Any]:
    """What a rule's constraints depend on: its feature without the name (a renamed rule is the same rule)."""
    return rule_to_feature(replace(rule, name=""))


def carried_weights(
    old: Spec, new: Spec, old_weights: Sequence[float | None] | None
) -> tuple[float | None, ...] | None:
    """The learned weights ``new`` keeps from ``old``, the version it was edited from: one entry per
    constraint of ``new`` (:func:`shared.rules.constraints.constraints_of` order).

    A constraint keeps ``old``'s weight (seconds per unit of its feature), matched by label, when
    its rule is in both versions unchanged (the same kind, polygon, direction and speed limit; a new
    name is no change) and ``old`` learned it. A constraint of a new or changed rule gets ``None``,
    its written (initial) weight, as before any learning (thesis 5.2.2). ``None`` when nothing is
    kept (``old`` learned nothing, or every learned rule changed).
    """
    if old_weights is None:
        return None
    before = {r.rule_id: _meaning(r) for r in old.rules}
    same = {r.rule_id for r in new.rules if before.get(r.rule_id) == _meaning(r)}
    learned = _weights_by_label(old, old_weights)
    kept = tuple(learned.get(c.label, ("", "", None))[2] if c.rule_id in same else None for c in constraints_of(new))
    return kept if any(w is not None for w in kept) else None


def diff_specs(
    old: Spec,
    new: Spec,
    old_weights: Sequence[float | None] | None = None,
    new_weights: Sequence[float | None] | None = None,
    *,
    rel_tol: float = 1e-9,
) -> SpecDiff:
    """Rule ids only in ``new`` (added), only in ``old`` (removed), or in both but different;
    and every constraint whose learned weight changed.

    Weights are matched by constraint label (``<rule id>[/lane<k>]/<kind>``, see
    :func:`shared.rules.constraints.constraints_of`), so a rule added or removed before a
    constraint does not shift the comparison. A weight counts as changed when
    ``|new - old| > rel_tol * max(|old|, |new|, 1)``, or when one side has a learned weight and
    the other none (``None``: the version was never revised by learning, or has no such
    constraint). Constraints without a weight on either side are not listed.
    """
    a = {r.rule_id: rule_to_feature(r) for r in old.rules}
    b = {r.rule_id: rule_to_feature(r) for r in new.rules}
    wa, wb = _weights_by_label(old, old_weights), _weights_by_label(new, new_weights)
    deltas = []
    for label in [*wa, *(k for k in wb if k not in wa)]:
        rule_id, name, x = wa.get(label, (None, "", None))
        rule_b, name_b, y = wb.get(label, (None, "", None))
        if x is None and y is None:
            continue
        if x is not None and y is not None and abs(y - x) <= rel_tol * max(abs(x), abs(y), 1.0):
            continue
        deltas.append(WeightDelta(label, rule_b or rule_id or "", name_b or name, x, y))
    return SpecDiff(
        added=tuple(k for k in b if k not in a),
        removed=tuple(k for k in a if k not in b),
        changed=tuple(k for k in b if k in a and a[k] != b[k]),
        weights=tuple(deltas),
    )
