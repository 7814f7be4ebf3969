"""Differences between two specification versions: rules added, removed and changed (by id),
and the learned weights that changed (by constraint label)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from shared.rules.constraints import constraints_of
from shared.rules.geojson import rule_to_feature
from shared.rules.model import Spec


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


def _weights_by_label(spec: Spec, weights: Sequence[float] | None) -> dict[str, tuple[str, str, float | None]]:
    """Each constraint's label -> (rule id, rule name, weight or None)."""
    names = {r.rule_id: r.name for r in spec.rules}
    cons = constraints_of(spec)
    if weights is not None and len(weights) != len(cons):
        weights = None  # weights of another constraint table cannot be matched by label
    return {
        c.label: (c.rule_id, names.get(c.rule_id, ""), None if weights is None else float(weights[c.index]))
        for c in cons
    }


def diff_specs(
    old: Spec,
    new: Spec,
    old_weights: Sequence[float] | None = None,
    new_weights: Sequence[float] | None = None,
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
