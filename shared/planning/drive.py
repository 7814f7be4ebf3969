"""Where a robot driving a timed path is at a given time: the states of a path, interpolated.

A path is ``times`` (s from its start, non-decreasing) and ``poses`` (n, 4): x m, y m, heading
rad, speed m/s in the map frame, one per time (:class:`~shared.contracts.common.RobotPathMsg`).
Between two states the position and speed change linearly and the heading turns the short way
round; before the first time the robot is at the first state, after the last at the last.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.errors import InvalidInput


@dataclass(frozen=True)
class DrivenPose:
    """A robot's place on its path at one time.

    Attributes
    ----------
    x, y : float
        Position in metres, map frame.
    heading : float
        Heading in radians, in ``[-pi, pi]``.
    speed : float
        Speed in m/s.
    elapsed_s : float
        Seconds driven along the path, in ``[0, duration]``.
    progress : float
        ``elapsed_s / duration`` in ``[0, 1]`` (1 for a path of one state or of duration 0).
    arrived : bool
        Whether the time is at or past the path's last state.
    """

    x: float
    y: float
    heading: float
    speed: float
    elapsed_s: float
    progress: float
    arrived: bool


def wrap_angle(a: float) -> float:
    """``a`` in radians, wrapped to ``[-pi, pi]``.

    Parameters
    ----------
    a : float
        An angle in radians.

    Returns
    -------
    float
        The same direction in ``[-pi, pi]``.
    """
    return math.remainder(a, 2 * math.pi)


def pose_at(times: npt.NDArray[np.float64], poses: npt.NDArray[np.float64], t: float) -> DrivenPose:
    """The pose of a robot ``t`` seconds after it started driving the path ``(times, poses)``.

    Parameters
    ----------
    times : ndarray of float, shape (n,)
        Seconds from the path's start, non-decreasing, one per state.
    poses : ndarray of float, shape (n, 4)
        x (m), y (m), heading (rad), speed (m/s) of each state, map frame.
    t : float
        Seconds since the robot started the path; below 0 is the start, past the end the end.

    Returns
    -------
    DrivenPose
        Position and speed interpolated linearly between the two states around ``t``, heading
        turned the short way round.

    Raises
    ------
    InvalidInput
        Naming ``poses`` for a path without states or whose shape does not match ``times``,
        ``times`` for decreasing times, ``t`` for a time that is not a finite number.
    """
    if poses.ndim != 2 or poses.shape[1] != 4 or poses.shape[0] == 0:
        raise InvalidInput("poses", "(n, 4) states, n >= 1: x m, y m, heading rad, speed m/s", poses.shape)
    if times.shape != (poses.shape[0],):
        raise InvalidInput("times", f"one time per pose ({poses.shape[0]})", times.shape)
    if times.size > 1 and bool((np.diff(times) < 0).any()):
        raise InvalidInput("times", "non-decreasing seconds from the path's start")
    if not math.isfinite(t):
        raise InvalidInput("t", "a finite number of seconds", t)
    start, end = float(times[0]), float(times[-1])
    duration = end - start
    elapsed = min(max(t, 0.0), duration)
    at = start + elapsed
    k = int(np.searchsorted(times, at, side="right"))  # times[k-1] <= at < times[k]
    if k >= times.size:
        x, y, heading, speed = (float(v) for v in poses[-1])
    elif k == 0:
        x, y, heading, speed = (float(v) for v in poses[0])
    else:
        t0, t1 = float(times[k - 1]), float(times[k])
        f = (at - t0) / (t1 - t0) if t1 > t0 else 1.0
        a, b = poses[k - 1], poses[k]
        x, y, speed = (float(a[i] + f * (b[i] - a[i])) for i in (0, 1, 3))
        heading = float(a[2]) + f * wrap_angle(float(b[2]) - float(a[2]))
    return DrivenPose(
        x=x,
        y=y,
        heading=wrap_angle(heading),
        speed=speed,
        elapsed_s=elapsed,
        progress=elapsed / duration if duration > 0 else 1.0,
        arrived=t >= duration,
    )
