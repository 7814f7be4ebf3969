"""A driving style's control set as paths to draw: each connection's trajectory from its start.

A stored style names each connection by what it means (``[p, v, dx, dy, h, v', member]``, see
:mod:`shared.control_sets.style`); the member's tangent length picks the cubic Bezier path of
thesis 8.1 (:func:`shared.control_sets.trajectories.bezier`). The paths start at ``(0, 0)`` with
heading ``p * 45`` degrees, in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.control_sets.style import DrivingStyle
from shared.control_sets.trajectories import bezier
from shared.errors import InvalidInput

SAMPLES = 17  # points per drawn path: smooth at the size the terminal draws a control set


@dataclass(frozen=True)
class Primitive:
    """One connection of a control set and the path of its chosen trajectory.

    Attributes
    ----------
    start_heading, start_speed:
        The start class: heading index 0 or 1 (0 or 45 degrees) and speed level.
    dx, dy:
        The end's offset in cells (map frame of the start).
    end_heading, end_speed:
        The end's heading index 0..7 (multiples of 45 degrees) and speed level.
    member:
        The family member (tangent length and duration factor) the style chose.
    points:
        ``(n, 2)`` metres from the start: the member's path.
    """

    start_heading: int
    start_speed: int
    dx: int
    dy: int
    end_heading: int
    end_speed: int
    member: int
    points: npt.NDArray[np.float64]


def primitives(style: DrivingStyle, samples: int = SAMPLES) -> list[Primitive]:
    """Every connection of ``style``'s control set with its path, in the style's order.

    Parameters
    ----------
    style:
        A validated driving style (:meth:`DrivingStyle.from_dict`).
    samples:
        Points per path, at evenly spaced curve parameters (2 to 257).

    Returns
    -------
    list of Primitive
        One per connection; ``points[0]`` is ``(0, 0)`` and ``points[-1]`` the end in metres.
    """
    if not 2 <= samples <= 257:
        raise InvalidInput("samples", "2 to 257 points per path", samples)
    rows = np.asarray(style.connections, dtype=np.int64).reshape(-1, 7)
    p, _, dx, dy, h, _, m = rows.T
    step = style.neighbourhood.step_m
    alpha = np.asarray(style.family.tangents, dtype=np.float64)[m // len(style.family.durations)]
    pts, _, _ = bezier(
        (dx * step).astype(np.float64),
        (dy * step).astype(np.float64),
        p * math.pi / 4,
        h * math.pi / 4,
        alpha,
        n=samples,
    )
    out = []
    for i, (p0, v0, x, y, h1, v1, member) in enumerate(rows.tolist()):
        out.append(Primitive(p0, v0, x, y, h1, v1, member, np.asarray(pts[i], dtype=np.float64)))
    return out
