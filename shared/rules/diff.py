"""Differences between two specification versions: rules added, removed and changed (by id)."""

from __future__ import annotations

from dataclasses import dataclass

from shared.rules.geojson import rule_to_feature
from shared.rules.model import Spec


@dataclass(frozen=True)
class SpecDiff:
    added: tuple[str, ...]
    removed: tuple[str, ...]
    changed: tuple[str, ...]

    @property
    def empty(self) -> bool:
        return not (self.added or self.removed or self.changed)


def diff_specs(old: Spec, new: Spec) -> SpecDiff:
    """Rule ids only in ``new`` (added), only in ``old`` (removed), or in both but different."""
    a = {r.rule_id: rule_to_feature(r) for r in old.rules}
    b = {r.rule_id: rule_to_feature(r) for r in new.rules}
    return SpecDiff(
        added=tuple(k for k in b if k not in a),
        removed=tuple(k for k in a if k not in b),
        changed=tuple(k for k in b if k in a and a[k] != b[k]),
    )
