"""Traffic rules (GeoJSON), the signed constraints they yield, and the edge feature matrix."""

from shared.rules.constraints import Constraint, ConstraintKind, constraints_of
from shared.rules.model import Rule, RuleKind, Spec

__all__ = ["Constraint", "ConstraintKind", "Rule", "RuleKind", "Spec", "constraints_of"]
