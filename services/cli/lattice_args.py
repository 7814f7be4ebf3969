"""Command-line flags for a site's lattice (``prefleet import``, ``prefleet demo``)."""

from __future__ import annotations

import argparse

from pydantic import ValidationError

from shared.contracts.base import invalid_input
from shared.contracts.common import LatticeSettings
from shared.errors import InvalidInput
from shared.lattice.config import LatticeConfig, RoadmapConfig
from shared.rules.measure import MODES


def add_lattice_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("lattice", "the motion graph the site plans on (defaults: shared/lattice/config.py)")
    g.add_argument("--roadmap", action="store_true", help="plan on the grid roadmap of thesis ch. 4-6 instead")
    g.add_argument("--step", type=float, default=None, help="lattice step in metres")
    g.add_argument("--speeds", default=None, help="speed levels in m/s, comma-separated (lattice: starting at 0)")
    g.add_argument("--turn-speed", type=float, default=None, help="highest speed of a turning arc, m/s")
    g.add_argument("--footprint", type=float, default=None, help="robot radius in metres")
    g.add_argument("--connectivity", type=int, choices=(4, 8), default=None, help="roadmap neighbours")
    g.add_argument("--features", choices=MODES, default=None, help="how violations are measured")


def lattice_from_args(args: argparse.Namespace) -> LatticeSettings | None:
    """The settings the flags ask for, validated; None when no flag was given (the site's default)."""
    given = [args.step, args.speeds, args.turn_speed, args.footprint, args.connectivity, args.features]
    if not args.roadmap and all(v is None for v in given):
        return None
    base = LatticeSettings.of(RoadmapConfig() if args.roadmap else LatticeConfig())
    changes: dict[str, object] = {}
    if args.step is not None:
        changes["step_m"] = args.step
    if args.speeds is not None:
        try:
            changes["speeds_mps"] = [float(v) for v in args.speeds.split(",")]
        except ValueError:
            raise InvalidInput("--speeds", "comma-separated numbers", args.speeds) from None
    if args.turn_speed is not None:
        changes["max_turn_speed_mps"] = args.turn_speed
    if args.footprint is not None:
        changes["footprint_radius_m"] = args.footprint
    if args.connectivity is not None:
        changes["connectivity"] = args.connectivity
    if args.features is not None:
        changes["features"] = args.features
    try:
        settings = LatticeSettings.model_validate({**base.model_dump(), **changes})
    except ValidationError as exc:
        raise invalid_input(exc, ("lattice",)) from None
    settings.config()  # the core's own checks (ascending speeds, turning speed, ...)
    return settings
