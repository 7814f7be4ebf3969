from __future__ import annotations

import math

import numpy as np
import pytest

from shared.control_sets.neighbourhood import Neighbourhood
from shared.control_sets.trajectories import Family, TrajectoryLibrary, bezier, build_library, check_weights, quintic
from shared.errors import InvalidInput


def _member(lib: TrajectoryLibrary, *conn: int) -> int:
    """Connection id of (start heading 0|1, start speed, dx, dy, end heading, end speed)."""
    p, v, dx, dy, h, v2 = conn
    nb = lib.neighbourhood
    return (p * nb.n_speeds + v) * nb.n_box_states + int(nb.box_state(nb.box_position(dx, dy), h, v2))


def test_the_quintic_meets_its_boundary_conditions() -> None:
    q, dq, ddq = quintic(np.array([0.4, 1.0, 1.7]), np.array([1.3, 1.0, 0.2]), n=201)
    assert np.allclose(q[:, 0], 0) and np.allclose(q[:, -1], 1)
    assert np.allclose(dq[:, 0], [0.4, 1.0, 1.7]) and np.allclose(dq[:, -1], [1.3, 1.0, 0.2])
    assert np.allclose(ddq[:, [0, -1]], 0)
    assert np.allclose(q[1], np.linspace(0, 1, 201))  # equal end slopes of 1: constant speed
    # q' is the derivative of q
    assert np.allclose(np.gradient(q[0], 1 / 200), dq[0], atol=1e-3)


def test_a_bezier_arc_has_the_curvature_of_a_quarter_circle() -> None:
    # the quarter circle of radius 2 from (0, 0) heading 0 to (2, 2) heading 90 degrees; alpha = 0.5523 / sqrt(2)
    alpha = 4 / 3 * math.tan(math.pi / 8) / math.sqrt(2)
    pts, tangent, kappa = bezier(
        np.array([2.0]), np.array([2.0]), np.array([0.0]), np.array([math.pi / 2]), np.array([alpha])
    )
    # the classic cubic approximation: on the circle (centre (0, 2)) to 0.03 %, curvature within 2.5 %
    assert np.allclose(np.hypot(pts[0, :, 0], pts[0, :, 1] - 2.0), 2.0, rtol=3e-4)
    assert np.allclose(kappa, 0.5, rtol=0.025)
    assert math.isclose(tangent[0, -1], math.pi / 2, abs_tol=1e-9)


def test_constant_speed_straight_members_cost_travel_time_only(small_library: TrajectoryLibrary) -> None:
    lib = small_library
    b = _member(lib, 0, 1, 3, 0, 0, 1)  # 3 m straight at 1 m/s
    f = lib.family.durations.index(1.0)
    members = [a * len(lib.family.durations) + f for a in range(len(lib.family.tangents))]
    assert np.allclose(lib.raw[b, members], [3.0, 0.0, 0.0], atol=1e-9)
    assert bool(lib.feasible[b, members].all())
    # slowing down in the middle (f > 1) takes longer and accelerates
    slow = len(lib.family.durations) - 1
    assert lib.raw[b, slow, 0] > 3.0 and lib.raw[b, slow, 1] > 0


def test_a_turn_at_speed_accelerates_sideways_with_v_squared_kappa(small_library: TrajectoryLibrary) -> None:
    lib = small_library
    f = lib.family.durations.index(1.0)
    fast, slow = _member(lib, 0, 1, 2, 2, 2, 1), _member(lib, 0, 0, 2, 2, 2, 0)
    m = f  # tangent 0.4, constant speed
    assert lib.raw[fast, m, 2] > 0
    # a_lat = v^2 kappa: peaks scale with v^2 = 4, integrals of a_lat^2 dt with v^4 / v = 8
    assert math.isclose(lib.peaks[fast, m, 1] / lib.peaks[slow, m, 1], 4.0, rel_tol=1e-6)
    assert math.isclose(lib.raw[fast, m, 2] / lib.raw[slow, m, 2], 8.0, rel_tol=1e-6)


def test_cusps_and_limit_breaking_members_are_infeasible(small_library: TrajectoryLibrary) -> None:
    lib = small_library
    # straight ahead but ending reversed: the collinear curve stops and turns back (a cusp)
    reverse = _member(lib, 0, 0, 1, 0, 4, 0)
    assert not lib.usable[reverse]
    # every feasible member respects the limits and never exceeds the top speed
    ok = lib.feasible
    assert bool((lib.peaks[ok][:, 0] <= lib.family.max_lon_mps2 + 1e-9).all())
    assert bool((lib.peaks[ok][:, 1] <= lib.family.max_lat_mps2 + 1e-9).all())
    assert bool((lib.top_speed[ok] <= max(lib.neighbourhood.speeds_mps) + 1e-9).all())


def test_optimal_members_minimise_the_weighted_features(small_library: TrajectoryLibrary) -> None:
    w = np.array([0.2, 0.7, 0.4])
    member, cost = small_library.optimal_members(w)
    costs = np.where(small_library.feasible, small_library.features @ w, np.inf)
    assert np.array_equal(cost, costs.min(axis=1))
    b = np.nonzero(np.isfinite(cost))[0]
    assert np.allclose(costs[b, member[b]], cost[b])
    assert np.array_equal(np.isfinite(cost), small_library.usable)


def test_the_scales_are_the_medians_of_the_feasible_features() -> None:
    lib = build_library(Neighbourhood(step_m=1.0, speeds_mps=(1.0,), x_cells=(1, 2), y_cells=(-1, 1)))
    ok = lib.raw[lib.feasible]
    assert math.isclose(lib.scales[0], float(np.median(ok[:, 0])))
    assert np.allclose(np.median(lib.features[lib.feasible][:, 0]), 1.0)


@pytest.mark.parametrize("w", [[1, 2], [-1, 0, 1], [0, 0, 0], [np.nan, 1, 1]])
def test_weights_are_three_finite_non_negative_numbers(w: list[float]) -> None:
    with pytest.raises(InvalidInput, match="weights"):
        check_weights(w)


def test_bad_families_are_refused() -> None:
    with pytest.raises(InvalidInput, match=r"family\.tangents"):
        Family(tangents=())
    with pytest.raises(InvalidInput, match=r"family\.max_lat_mps2"):
        Family(max_lat_mps2=0.0)
    with pytest.raises(InvalidInput, match="family"):
        Family.from_dict({"tangents": [1.0]})
    fam = Family(tangents=(0.5,), durations=(1.0, 1.2))
    assert Family.from_dict(fam.to_dict()) == fam
