"""What a recorded drive must look like before a style is learned from it.

A demonstration is a timed pose sequence ``t, x, y, heading, speed`` (s, m, m, rad, m/s). The
features of :mod:`shared.control_sets.demonstrations` read only its times, speeds and headings,
and its first and last positions give the task; so a recording whose columns disagree would be
learned from without a word: a localisation jump moves the goal, speeds in km/h multiply the
longitudinal jerk, headings in degrees turn the robot by radians between samples. Each check
below compares two columns that describe the same motion and names the first row that breaks
it (a CSV's line: :func:`shared.control_sets.demonstrations.parse_demonstration_csv`).

- Every number is within ``MAX_ABS`` and ``t`` increases by at least ``MIN_DT_S`` a row (a
  recording at up to 1 MHz), so that no difference, distance or acceleration below overflows:
  an infinite one would pass the comparisons (``nan`` compares false) and reach the features.
- ``t`` strictly increases; speeds are ``>= 0`` (the lattice does not reverse).
- **No jump**: between two rows the position moves at most ``JUMP_FACTOR`` times what the two
  rows' larger speed covers in that time, plus ``JUMP_M`` for localisation noise.
- **Speeds in m/s**: the distance the speeds add up to (trapezoid rule) and the distance the
  positions cover agree within a factor ``DISTANCE_FACTOR`` (plus ``JUMP_M``).
- **Headings along the travel**: over each stretch of ``CHORD_M`` (straight line, so a robot
  standing still with a jittering position adds nothing), the direction moved is within
  ``HEADING_OFF_RAD`` of the heading at one of its ends or of their mean (the chord of a
  circular arc points along the mean, however sparse the samples; a robot turning on the spot
  keeps the heading of one end).
- **Radians**: headings beyond a full turn that fit the direction of travel twice as well
  (median over the stretches) when read as degrees are degrees.

Positions are measured over those stretches too, so noise of a few centimetres at any sampling
rate passes every check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.errors import Excerpt, InvalidInput

FloatArray = npt.NDArray[np.float64]

JUMP_M = 0.5  # position noise allowed between two rows, m
JUMP_FACTOR = 1.5  # times the distance the rows' speeds cover
DISTANCE_FACTOR = 2.0  # speeds' distance against the positions' distance
CHORD_M = 0.25  # stretch over which the direction of travel is measured, m
HEADING_OFF_RAD = math.pi / 4
MAX_ABS = 1e12  # any time (epoch seconds are 1.8e9), position, heading or speed, in its unit
MIN_DT_S = 1e-6  # between two rows


@dataclass(frozen=True)
class PoseProblem:
    """The first thing wrong with a recorded drive: its row (``None``: the drive as a whole),
    the column(s) to blame, what was expected and what was found."""

    row: int | None
    column: str | None  # None: the whole row (or drive)
    expected: str
    got: object


def pose_problem(poses: npt.ArrayLike) -> PoseProblem | None:
    """The first problem of an ``(n, 5)`` array of ``t, x, y, heading, speed`` rows, or ``None``.

    Parameters
    ----------
    poses:
        The recorded rows (s, m, m, rad, m/s).

    Returns
    -------
    PoseProblem or None
        The first problem found (module docstring), in the order of the checks there.
    """
    p = np.asarray(poses, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 5:
        return PoseProblem(None, None, "rows of 5 numbers t, x, y, heading, speed", list(p.shape))
    if p.shape[0] < 2:
        return PoseProblem(None, None, "at least 2 poses (rows after the header) from the start to the goal", len(p))
    bad = np.nonzero(~np.isfinite(p).all(axis=1))[0]
    if bad.size:
        return PoseProblem(int(bad[0]), None, "5 finite numbers t, x, y, heading, speed", p[bad[0]].tolist())
    big = np.nonzero((np.abs(p) > MAX_ABS).any(axis=1))[0]
    if big.size:
        return PoseProblem(int(big[0]), None, f"5 numbers of at most {MAX_ABS:g} in size", p[big[0]].tolist())
    t, xy, heading, v = p[:, 0], p[:, 1:3], p[:, 3], p[:, 4]
    dt = np.diff(t)
    if bool((dt < MIN_DT_S).any()):
        i = int(np.argmax(dt < MIN_DT_S)) + 1
        after = f"a time at least {MIN_DT_S:g} s after the previous row's {t[i - 1]:g} s (rows sorted by t)"
        return PoseProblem(i, "t", after, Excerpt(f"{t[i]:g} s"))
    if bool((v < 0).any()):
        i = int(np.argmax(v < 0))
        return PoseProblem(i, "speed", "a speed >= 0 m/s (a drive forwards)", Excerpt(f"{v[i]:g} m/s"))
    step = np.hypot(*np.diff(xy, axis=0).T)
    covered = np.maximum(v[1:], v[:-1]) * dt
    allowed = JUMP_FACTOR * covered + JUMP_M
    if bool((step > allowed).any()):
        i = int(np.argmax(step > allowed))
        return PoseProblem(
            i + 1,
            "position",
            f"a position at most {allowed[i]:.2f} m from the previous row's (its speeds cover"
            f" {covered[i]:.2f} m in {dt[i]:g} s)",
            Excerpt(f"a jump of {step[i]:.2f} m"),
        )
    ends = _stretches(xy, step)
    return _heading_problem(xy, heading, ends) or _distance_problem(xy, v, dt, ends)


def _stretches(xy: npt.NDArray[np.float64], step: npt.NDArray[np.float64]) -> list[int]:
    """Rows that end each stretch of at least :data:`CHORD_M` in a straight line from the last one (row 0 first).

    A straight line is never longer than the path, so each search starts where the path from
    the last end reaches :data:`CHORD_M` (``step``: the distances between rows).
    """
    along = np.concatenate([[0.0], np.cumsum(step)])
    xs, ys = xy[:, 0].tolist(), xy[:, 1].tolist()
    ends, n = [0], len(xs)
    while True:
        a = ends[-1]
        j = max(a + 1, int(np.searchsorted(along, along[a] + CHORD_M)))
        while j < n and math.hypot(xs[j] - xs[a], ys[j] - ys[a]) < CHORD_M:
            j += 1
        if j >= n:
            return ends
        ends.append(j)


def _offsets(xy: npt.NDArray[np.float64], heading: npt.NDArray[np.float64], ends: list[int]) -> FloatArray:
    """Per stretch, how far (rad) the direction moved is from the heading nearest it: at either end or
    their circular mean (the chord's direction on a circular arc, however far it turns)."""
    a, b = np.asarray(ends[:-1]), np.asarray(ends[1:])
    moved = np.arctan2(xy[b, 1] - xy[a, 1], xy[b, 0] - xy[a, 0])
    ha, hb = heading[a], heading[b]
    mean = ha + 0.5 * np.angle(np.exp(1j * (hb - ha)))
    off = [np.abs(np.angle(np.exp(1j * (h - moved)))) for h in (ha, hb, mean)]
    return np.asarray(np.minimum.reduce(off), dtype=np.float64)


def _heading_problem(
    xy: npt.NDArray[np.float64], heading: npt.NDArray[np.float64], ends: list[int]
) -> PoseProblem | None:
    if len(ends) < 2:
        return None  # it never moved CHORD_M: nothing to compare the headings with
    off = _offsets(xy, heading, ends)
    if bool((np.abs(heading) > 2 * math.pi).any()):
        as_degrees = _offsets(xy, np.radians(heading), ends)
        if float(np.median(as_degrees)) < 0.5 * float(np.median(off)):
            i = int(np.argmax(np.abs(heading) > 2 * math.pi))
            return PoseProblem(
                i,
                "heading",
                "a heading in radians (read as degrees, these headings follow the direction of travel)",
                Excerpt(f"{heading[i]:g}"),
            )
    if bool((off > HEADING_OFF_RAD).any()):
        k = int(np.argmax(off > HEADING_OFF_RAD))
        b = ends[k + 1]
        moved = math.atan2(xy[b, 1] - xy[ends[k], 1], xy[b, 0] - xy[ends[k], 0])
        return PoseProblem(
            b,
            "heading",
            f"a heading within {math.degrees(HEADING_OFF_RAD):.0f} degrees of the direction the robot drove"
            f" over its last {CHORD_M:g} m, {moved:.2f} rad (a drive forwards, headings in radians)",
            Excerpt(f"{heading[b]:g}"),
        )
    return None


def _distance_problem(
    xy: npt.NDArray[np.float64], v: npt.NDArray[np.float64], dt: npt.NDArray[np.float64], ends: list[int]
) -> PoseProblem | None:
    moved = float(np.hypot(*np.diff(xy[[*ends, len(xy) - 1]], axis=0).T).sum())
    from_speeds = float(np.sum(0.5 * (v[1:] + v[:-1]) * dt))
    if from_speeds > DISTANCE_FACTOR * moved + JUMP_M or moved > DISTANCE_FACTOR * from_speeds + JUMP_M:
        return PoseProblem(
            None,
            "speed",
            f"speeds in m/s that add up to about the {moved:.1f} m the positions move",
            Excerpt(f"speeds adding up to {from_speeds:.1f} m"),
        )
    return None


def check_poses(poses: npt.ArrayLike, field: str = "poses") -> None:
    """Refuse a recording with a problem (:func:`pose_problem`).

    Parameters
    ----------
    poses:
        The recorded rows ``t, x, y, heading, speed``.
    field:
        How the caller names them.

    Raises
    ------
    InvalidInput
        For the first problem, naming ``field[row].column`` (``field.column`` for the drive as a whole).
    """
    problem = pose_problem(poses)
    if problem is not None:
        where = field if problem.row is None else f"{field}[{problem.row}]"
        column = "" if problem.column is None else f".{problem.column}"
        raise InvalidInput(where + column, problem.expected, problem.got)
