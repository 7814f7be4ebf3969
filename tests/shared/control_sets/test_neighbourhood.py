from __future__ import annotations

import numpy as np
import pytest

from shared.control_sets.neighbourhood import Neighbourhood, all_connections, rotate_cells
from shared.errors import InvalidInput


def test_the_thesis_box_has_672_connections_per_start() -> None:
    nb = Neighbourhood()  # x 1..4, y -3..3, 8 headings, 3 speeds
    conns = all_connections(nb)
    assert nb.n_classes == 6
    assert conns.count == 6 * 672
    assert np.bincount(conns.cls).tolist() == [672] * 6
    # every (class, box state) pair once, and target() inverts the enumeration
    assert len(set(zip(conns.cls.tolist(), conns.target.tolist(), strict=True))) == conns.count
    assert np.array_equal(conns.target, np.tile(np.arange(nb.n_box_states), 6))


def test_box_positions_and_states_round_trip() -> None:
    nb = Neighbourhood()
    pos = nb.positions
    assert np.array_equal(nb.box_position(pos[:, 0], pos[:, 1]), np.arange(pos.shape[0]))
    assert nb.box_position(0, 0) == -1 and nb.box_position(5, 0) == -1 and nb.box_position(1, 4) == -1
    s = nb.box_state(np.array([0, 27]), np.array([0, 7]), np.array([0, 2]))
    assert s.tolist() == [0, nb.n_box_states - 1]


def test_quarter_turns_rotate_counter_clockwise() -> None:
    x, y = rotate_cells(np.array([2, 2, 2, 2]), np.array([1, 1, 1, 1]), np.array([0, 1, 2, 3]))
    assert list(zip(x.tolist(), y.tolist(), strict=True)) == [(2, 1), (-1, 2), (-2, -1), (1, -2)]


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"step_m": 0.0}, "neighbourhood.step_m"),
        ({"speeds_mps": (1.0, 0.5)}, "neighbourhood.speeds_mps"),
        ({"speeds_mps": (0.0,)}, "neighbourhood.speeds_mps"),
        ({"x_cells": (0, 4)}, "neighbourhood.x_cells"),
        ({"y_cells": (3, -3)}, "neighbourhood.y_cells"),
    ],
)
def test_bad_neighbourhoods_are_refused_with_the_field(kwargs: dict, field: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(InvalidInput) as err:
        Neighbourhood(**kwargs)
    assert err.value.field == field


def test_the_dict_form_round_trips_and_is_validated() -> None:
    nb = Neighbourhood(step_m=0.5, speeds_mps=(0.0, 0.75, 1.5), x_cells=(1, 3), y_cells=(-1, 2))
    assert Neighbourhood.from_dict(nb.to_dict()) == nb
    with pytest.raises(InvalidInput, match=r"neighbourhood\.colour"):
        Neighbourhood.from_dict({**nb.to_dict(), "colour": 1})
    with pytest.raises(InvalidInput, match=r"neighbourhood\.x_cells"):
        Neighbourhood.from_dict({**nb.to_dict(), "x_cells": [1.5, 3]})
    with pytest.raises(InvalidInput, match=r"neighbourhood\.step_m"):
        Neighbourhood.from_dict({k: v for k, v in nb.to_dict().items() if k != "step_m"})
