"""Render a site, its rules and planned paths to PNG (the study's colours, thesis Fig. 5.1)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon as PolygonPatch

from shared.lattice.graph import MotionGraph
from shared.maps.grid import OccupancyGrid
from shared.planning.task import PlanResult
from shared.rules.model import RuleKind, Spec

RULE_COLOURS = {
    RuleKind.ONE_WAY_ROAD: "#2ca02c",
    RuleKind.TWO_WAY_ROAD: "#2ca02c",
    RuleKind.SPEED_LIMIT_ZONE: "#e6c700",
    RuleKind.AVOID_ZONE: "#d62728",
}


def render_site(
    path: Path,
    *,
    grid: OccupancyGrid,
    spec: Spec,
    graph: MotionGraph,
    paths: Sequence[tuple[str, PlanResult, str]],
    title: str,
) -> Path:
    """Write a PNG: grid (occupied black, unknown grey), rules, POIs and the given paths."""
    fig, ax = plt.subplots(figsize=(12, 12 * grid.height_m / grid.width_m + 0.8), dpi=110)
    img = np.where(grid.cells < 0, 0.75, np.where(grid.cells >= 50, 0.0, 1.0))
    xmin, ymin, xmax, ymax = grid.bounds
    ax.imshow(img, origin="lower", cmap="gray", vmin=0, vmax=1, extent=(xmin, xmax, ymin, ymax))
    for rule in spec.rules:
        colour = RULE_COLOURS[rule.kind]
        ax.add_patch(
            PolygonPatch(
                np.asarray(rule.polygon.exterior.coords),
                closed=True,
                facecolor=colour,
                edgecolor=colour,
                alpha=0.28,
                lw=1.0,
            )
        )
        if rule.direction is not None:
            c = rule.polygon.representative_point()
            dx, dy = rule.direction
            ax.annotate(
                "",
                xy=(c.x + dx, c.y + dy),
                xytext=(c.x - dx, c.y - dy),
                arrowprops={"arrowstyle": "->", "color": "#1a6b1a", "lw": 1.5},
            )
            if rule.kind is RuleKind.TWO_WAY_ROAD:
                ax.annotate(
                    "",
                    xy=(c.x - dx, c.y - dy - 0.01),
                    xytext=(c.x + dx, c.y + dy - 0.01),
                    arrowprops={"arrowstyle": "->", "color": "#1a6b1a", "lw": 0.8, "ls": "--"},
                )
    for poi in grid.points_of_interest:
        ax.plot(poi.x, poi.y, "o", ms=3, color="#1f3b73")
        ax.annotate(poi.name, (poi.x, poi.y), fontsize=6, xytext=(2, 2), textcoords="offset points")
    for label, res, colour in paths:
        xy = graph.state_xy(res.states)
        ax.plot(xy[:, 0], xy[:, 1], "-", color=colour, lw=2.0, alpha=0.9, label=label)
    if paths:
        ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
