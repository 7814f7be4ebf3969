"""Interpolating a timed path: position and speed linear between states, heading the short way."""

from __future__ import annotations

import math

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.planning.drive import pose_at, wrap_angle

TIMES = np.array([0.0, 2.0, 6.0])
POSES = np.array(
    [
        [0.0, 0.0, 0.0, 0.0],  # x m, y m, heading rad, speed m/s
        [2.0, 0.0, 0.0, 1.0],
        [2.0, 4.0, math.pi / 2, 1.0],
    ]
)


def test_between_two_states_position_and_speed_are_linear() -> None:
    p = pose_at(TIMES, POSES, 1.0)
    assert (p.x, p.y, p.speed) == pytest.approx((1.0, 0.0, 0.5))
    assert p.elapsed_s == 1.0 and p.progress == pytest.approx(1 / 6) and not p.arrived
    q = pose_at(TIMES, POSES, 4.0)  # halfway through the second leg
    assert (q.x, q.y, q.heading) == pytest.approx((2.0, 2.0, math.pi / 4))
    assert pose_at(TIMES, POSES, 2.0).x == pytest.approx(2.0)  # on a state: that state


def test_before_the_start_is_the_start_and_after_the_end_is_the_end_arrived() -> None:
    before = pose_at(TIMES, POSES, -3.0)
    assert (before.x, before.y, before.elapsed_s, before.arrived) == (0.0, 0.0, 0.0, False)
    after = pose_at(TIMES, POSES, 60.0)
    assert (after.x, after.y) == (2.0, 4.0) and after.elapsed_s == 6.0 and after.progress == 1.0 and after.arrived
    assert pose_at(TIMES, POSES, 6.0).arrived


def test_the_heading_turns_the_short_way_round_and_stays_in_minus_pi_to_pi() -> None:
    times = np.array([0.0, 1.0])
    poses = np.array([[0.0, 0.0, math.radians(170), 1.0], [1.0, 0.0, math.radians(-170), 1.0]])
    mid = pose_at(times, poses, 0.5).heading
    assert abs(abs(mid) - math.pi) < 1e-9  # through 180 degrees, not through 0
    assert -math.pi <= pose_at(times, poses, 0.75).heading <= math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def test_a_path_of_one_state_has_arrived_at_once() -> None:
    p = pose_at(np.array([0.0]), np.array([[5.0, 6.0, 0.0, 0.0]]), 0.0)
    assert (p.x, p.y, p.progress, p.arrived) == (5.0, 6.0, 1.0, True)


def test_times_that_do_not_start_at_zero_count_from_the_first_state() -> None:
    p = pose_at(TIMES + 10.0, POSES, 1.0)
    assert p.x == pytest.approx(1.0) and p.elapsed_s == 1.0


@pytest.mark.parametrize(
    ("times", "poses", "t", "field"),
    [
        (np.zeros(0), np.zeros((0, 4)), 0.0, "poses"),  # a stop order has no states to drive
        (np.array([0.0, 1.0]), np.zeros((2, 3)), 0.0, "poses"),
        (np.array([0.0]), np.zeros((2, 4)), 0.0, "times"),
        (np.array([0.0, 2.0, 1.0]), np.zeros((3, 4)), 0.0, "times"),
        (TIMES, POSES, math.nan, "t"),
    ],
)
def test_a_path_that_cannot_be_driven_is_refused_naming_the_field(
    times: np.ndarray, poses: np.ndarray, t: float, field: str
) -> None:
    with pytest.raises(InvalidInput) as err:
        pose_at(times, poses, t)
    assert err.value.field == field
