"""Configuration of the motion-graph builders (validated once, passed down)."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from shared.errors import InvalidInput


@dataclass(frozen=True)
class LatticeConfig:
    """State lattice (thesis 3.1.2, 8.3): states (x, y, heading in 8 directions, speed level).

    Attributes
    ----------
    step_m:
        Spacing of lattice positions in metres.
    speeds_mps:
        Discrete speed levels in m/s, ascending; level 0 must be 0 (standing still).
    max_turn_speed_mps:
        Turning arcs are allowed at moving speed levels up to this speed.
    rotate_rad_s:
        Angular speed of turning in place at level 0 (0 disables it).
    footprint_radius_m:
        Robot disc radius; obstacles are inflated by it.
    feature_samples:
        Points per edge at which rules are evaluated (fractions 1/K, 2/K, ..., 1 of the motion).
    """

    step_m: float = 0.5
    speeds_mps: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5)
    max_turn_speed_mps: float = 1.0
    rotate_rad_s: float = 1.0
    footprint_radius_m: float = 0.3
    feature_samples: int = 4

    def __post_init__(self) -> None:
        _positive("step_m", self.step_m)
        s = self.speeds_mps
        if len(s) < 3 or s[0] != 0.0 or any(b <= a for a, b in itertools.pairwise(s)):
            raise InvalidInput("speeds_mps", "at least 3 ascending speed levels starting at 0.0", s)
        if self.max_turn_speed_mps < s[1]:
            raise InvalidInput(
                "max_turn_speed_mps", f"at least the lowest moving speed {s[1]}", self.max_turn_speed_mps
            )
        if self.rotate_rad_s < 0 or not math.isfinite(self.rotate_rad_s):
            raise InvalidInput("rotate_rad_s", "a finite angular speed >= 0", self.rotate_rad_s)
        _non_negative("footprint_radius_m", self.footprint_radius_m)
        if not 1 <= self.feature_samples <= 16:
            raise InvalidInput("feature_samples", "an integer in 1..16", self.feature_samples)


@dataclass(frozen=True)
class RoadmapConfig:
    """Roadmap grid of thesis chapters 4-6: an 8-connected grid multigraph whose parallel
    edges are the same move at different speeds."""

    step_m: float = 1.0
    speeds_mps: tuple[float, ...] = (0.5, 1.0)
    footprint_radius_m: float = 0.3
    feature_samples: int = 4
    connectivity: int = 8

    def __post_init__(self) -> None:
        _positive("step_m", self.step_m)
        if self.connectivity not in (4, 8):
            raise InvalidInput("connectivity", "4 or 8 neighbours", self.connectivity)
        if not self.speeds_mps or any(v <= 0 or not math.isfinite(v) for v in self.speeds_mps):
            raise InvalidInput("speeds_mps", "one or more positive speeds", self.speeds_mps)
        _non_negative("footprint_radius_m", self.footprint_radius_m)
        if not 1 <= self.feature_samples <= 16:
            raise InvalidInput("feature_samples", "an integer in 1..16", self.feature_samples)


def _positive(name: str, v: float) -> None:
    if not (math.isfinite(v) and v > 0):
        raise InvalidInput(name, "a positive finite number", v)


def _non_negative(name: str, v: float) -> None:
    if not (math.isfinite(v) and v >= 0):
        raise InvalidInput(name, "a finite number >= 0", v)


GraphConfig = LatticeConfig | RoadmapConfig
