"""A style's control set drawn: each connection's path is the one its lattice edges follow."""

from __future__ import annotations

import math

import numpy as np
import pytest

from shared.control_sets.drawing import primitives
from shared.control_sets.trajectories import TrajectoryLibrary
from shared.errors import InvalidInput
from tests.style_example import small_style


def test_each_drawn_path_is_the_trajectory_the_library_holds_for_its_connection(
    small_library: TrajectoryLibrary,
) -> None:
    style = small_style()
    nb = style.neighbourhood
    assert (nb, style.family) == (small_library.neighbourhood, small_library.family)
    drawn = primitives(style, samples=129)  # the library's own sampling
    assert len(drawn) == len(style.connections) > 0
    for prim, row in zip(drawn, style.connections, strict=True):
        p, v, dx, dy, h, v2, m = row
        assert (prim.start_heading, prim.start_speed, prim.dx, prim.dy, prim.end_heading, prim.end_speed) == row[:6]
        b = (p * nb.n_speeds + v) * nb.n_box_states + int(nb.box_state(nb.box_position(dx, dy), h, v2))
        shape = small_library.shapes.points[small_library.shape[b, m]]
        np.testing.assert_allclose(prim.points, shape, atol=1e-12)
        assert prim.points[0] == pytest.approx([0.0, 0.0])
        assert prim.points[-1] == pytest.approx([dx * nb.step_m, dy * nb.step_m])
        first = prim.points[1] - prim.points[0]  # leaves along the start heading
        assert math.atan2(first[1], first[0]) == pytest.approx(p * math.pi / 4, abs=0.2)


def test_a_number_of_points_out_of_range_is_refused_naming_it() -> None:
    with pytest.raises(InvalidInput, match="samples"):
        primitives(small_style(), samples=1)
