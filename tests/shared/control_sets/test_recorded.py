"""Recorded drives: the mistakes a recording makes are named by their row, and real recordings pass.

A recording is made here as a robot would log it: a speed profile and a yaw rate integrated at a
sampling rate (:func:`drive`), optionally with localisation and heading noise.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from shared.control_sets.demonstrations import parse_demonstration_csv, path_poses
from shared.control_sets.lattice import LatticeBuilder
from shared.control_sets.learning import full_lattice, plan_style, style_planner
from shared.control_sets.recorded import check_poses, pose_problem
from shared.control_sets.trajectories import TrajectoryLibrary
from shared.errors import FormatError, InvalidInput
from shared.maps.grid import OccupancyGrid
from shared.planning import Pose, Task

Segments = list[tuple[float, float, float, float]]  # duration s, speed from, speed to (m/s), yaw rate rad/s
TURNING: Segments = [(3, 0.5, 1.0, 0.0), (4, 1.0, 1.0, 0.3), (3, 1.0, 0.5, -0.5)]


def drive(heading: float, segments: Segments, hz: float = 10.0, t0: float = 0.0) -> np.ndarray:
    """Rows t, x, y, heading, speed of a drive from (10, 10) m (smooth speed changes, constant yaw rates)."""
    x, y, th, t = 10.0, 10.0, heading, t0
    rows = [(t, x, y, th, segments[0][1])]
    for duration, v0, v1, yaw in segments:
        n = round(duration * hz)
        for i in range(1, n + 1):
            s = i / n
            v = v0 + (v1 - v0) * (3 * s * s - 2 * s**3)
            th += yaw / hz
            x, y, t = x + v * math.cos(th) / hz, y + v * math.sin(th) / hz, t + 1 / hz
            rows.append((t, x, y, th, v))
    return np.array(rows)


def noisy(p: np.ndarray, seed: int) -> np.ndarray:
    """2 cm of position noise, 0.03 rad of heading noise, 0.02 m/s of speed noise."""
    rng = np.random.default_rng(seed)
    q = p.copy()
    q[:, 1:3] += rng.normal(0, 0.02, (len(p), 2))
    q[:, 3] += rng.normal(0, 0.03, len(p))
    q[:, 4] = np.maximum(0, q[:, 4] + rng.normal(0, 0.02, len(p)))
    return q


@pytest.mark.parametrize("heading", [0.0, math.pi / 2, math.pi, -math.pi / 2, 0.1])
def test_recordings_as_robots_log_them_pass(heading: float) -> None:
    for hz in (1, 2, 10, 50, 200):
        assert pose_problem(noisy(drive(heading, TURNING, hz), seed=hz)) is None, hz
    p = drive(heading, TURNING)
    assert pose_problem(p + np.array([1.77e9, 0, 0, 0, 0])) is None  # epoch times
    assert pose_problem(p + np.array([0, 0, 0, 4 * math.pi, 0])) is None  # unwrapped odometry yaw, two turns on
    rng = np.random.default_rng(1)  # standing 5 s with a jittering position at 100 Hz, then driving off
    still = np.array([(i / 100, 10 + rng.normal(0, 0.01), 10 + rng.normal(0, 0.01), heading, 0.0) for i in range(500)])
    assert pose_problem(np.vstack([still, drive(heading, TURNING[:2], 100, t0=5.0)[1:]])) is None
    spin = np.array([(i / 10, 10.0, 10.0, heading + i * math.pi / 40, 0.0) for i in range(21)])  # a quarter turn
    assert pose_problem(np.vstack([spin, drive(heading + math.pi / 2, TURNING[:1], t0=2.0)[1:]])) is None


def test_the_lattices_own_drives_pass_however_sparsely_sampled(small_library: TrajectoryLibrary) -> None:
    builder = LatticeBuilder(OccupancyGrid(np.zeros((16, 16), dtype=np.int8), 0.5), small_library)
    rng = np.random.default_rng(2)
    checked = 0
    for w in rng.uniform(0.05, 1.0, (3, 3)):
        lattice = full_lattice(builder, w)
        planner = style_planner(lattice)
        for _ in range(8):
            x0, y0, x1, y1 = (float(v) + 0.5 for v in rng.integers(0, 8, 4))
            if abs(x0 - x1) + abs(y0 - y1) < 3:
                continue
            task = Task("t", Pose(x0, y0, int(rng.integers(8)), int(rng.integers(2))), Pose(x1, y1))
            edges = plan_style(planner, lattice, task, w)
            for per_edge in (2, 4, 16):
                assert pose_problem(path_poses(lattice, edges, [x0, y0], per_edge=per_edge)) is None
                checked += 1
    assert checked >= 30


def test_mistakes_are_named_by_their_row() -> None:
    p = drive(math.pi / 2, TURNING)
    jump = p.copy()
    jump[40:, 1] += 8.0  # the localisation re-fixed 8 m further on
    found = pose_problem(jump)
    moved = float(np.hypot(*(jump[40, 1:3] - jump[39, 1:3])))
    assert (
        found is not None and (found.row, found.column) == (40, "position") and found.got == f"a jump of {moved:.2f} m"
    )
    unsorted = p[[0, 1, 3, 2, *range(4, len(p))]]
    found = pose_problem(unsorted)
    assert found is not None and (found.row, found.column) == (3, "t")
    backwards = p.copy()
    backwards[60, 4] = -0.3
    found = pose_problem(backwards)
    assert found is not None and (found.row, found.column) == (60, "speed")
    one = pose_problem(p[:1])
    assert one is not None and one.row is None and one.got == 1
    finite = p.copy()
    finite[7, 2] = math.nan
    found = pose_problem(finite)
    assert found is not None and (found.row, found.column) == (7, None)


def test_speeds_in_other_units_than_the_positions_are_refused() -> None:
    p = drive(0.3, TURNING)
    for scale in (3.6, 1 / 3.6):  # km/h; positions covering 3.6 times what the speeds say
        q = p.copy()
        q[:, 4] *= scale
        found = pose_problem(q)
        assert found is not None and (found.row, found.column) == (None, "speed"), scale
    ms = p.copy()
    ms[:, 0] *= 1000  # times in milliseconds
    found = pose_problem(ms)
    assert found is not None and found.column == "speed"


def test_headings_in_degrees_or_against_the_travel_are_refused() -> None:
    for heading in (math.pi / 2, math.pi, -math.pi / 2, 0.1):
        p = drive(heading, TURNING)
        degrees = p.copy()
        degrees[:, 3] = np.degrees(p[:, 3])
        found = pose_problem(degrees)
        assert found is not None and found.column == "heading" and "degrees" in found.expected, heading
        reversing = p.copy()
        reversing[:, 3] += math.pi  # driven backwards, or a frame turned half round
        found = pose_problem(reversing)
        assert found is not None and found.column == "heading" and found.row is not None, heading


def test_check_poses_names_the_field() -> None:
    p = drive(0.0, TURNING)
    p[5, 0] = p[4, 0]
    with pytest.raises(InvalidInput) as err:
        check_poses(p, "demonstration.poses")
    assert err.value.field == "demonstration.poses[5].t"
    with pytest.raises(InvalidInput) as err:
        check_poses(p[:1])
    assert err.value.field == "poses"


@pytest.mark.parametrize(
    ("rows", "row", "column"),
    [
        # t overflows between the rows: every jump and distance comparison was with nan, and passed
        ([(-1e308, 0.5, 0.5, 0.86, 0.0), (1e308, 6.5, 7.5, 0.86, 0.0)], 0, None),
        ([(0, 1e300, 0.5, 0.0, 1.0), (1, 1e300, 0.5, 0.0, 1.0)], 0, None),  # a position no map has
        ([(0, 0, 0, 0, 1e300), (1e-300, 1, 0, 0.1, 1e300), (2e-300, 2, 0, 0.2, 1e300)], 0, None),
        ([(0, 0, 0, 0, 1.0), (1e-300, 0.0, 0, 0.1, 1.0), (1, 1, 0, 0.1, 1.0)], 1, "t"),  # yaw rate 1e299 rad/s
    ],
)
def test_numbers_too_large_or_too_close_in_time_are_refused(
    rows: list[tuple[float, ...]], row: int, column: str | None
) -> None:
    found = pose_problem(np.array(rows))
    assert found is not None and (found.row, found.column) == (row, column), found


def test_a_recording_that_overflows_is_refused_by_its_line_before_any_learning() -> None:
    text = "t,x,y,heading,speed\n-1e308,0.5,0.5,0.86,0\n1e308,6.5,7.5,0.86,0\n"
    with pytest.raises(FormatError) as err:  # before: read, then learned from with features [inf, nan, nan]
        parse_demonstration_csv(text, "drive.csv")
    assert err.value.field == "drive.csv:line 2" and "at most 1e+12" in err.value.message
