import math

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.lattice.config import LatticeConfig, RoadmapConfig
from shared.lattice.primitives import ARC, MOVE, ROTATE, STRAIGHT, lattice_primitives, roadmap_primitives


def test_straight_durations_use_the_mean_speed() -> None:
    cfg = LatticeConfig(step_m=0.5, speeds_mps=(0.0, 0.5, 1.0))
    t = lattice_primitives(cfg)
    sel = (t.kind == STRAIGHT) & (t.start_heading == 0)
    pairs = {
        (int(a), int(b)): float(d)
        for a, b, d in zip(t.start_speed[sel], t.end_speed[sel], t.duration[sel], strict=True)
    }
    assert pairs[(0, 1)] == pytest.approx(0.5 / 0.25)  # accelerate from rest: mean 0.25 m/s
    assert pairs[(1, 1)] == pytest.approx(1.0)
    assert pairs[(2, 1)] == pytest.approx(0.5 / 0.75)
    assert (0, 0) not in pairs and (0, 2) not in pairs  # one level at a time, never 0 -> 0
    diag = (t.kind == STRAIGHT) & (t.start_heading == 1) & (t.start_speed == 1) & (t.end_speed == 1)
    assert float(t.duration[diag][0]) == pytest.approx(math.sqrt(2) * 0.5 / 0.5)


def test_arcs_turn_45_degrees_and_end_on_the_lattice() -> None:
    t = lattice_primitives(LatticeConfig())
    steps = t.steps
    for p in np.nonzero(t.kind == ARC)[0]:
        h0, h1 = int(t.start_heading[p]), int(t.end_heading[p])
        assert (h1 - h0) % 8 in (1, 7)
        g = t.geometries[int(t.geometry[p])]
        end = g.polyline[-1] / 0.5
        assert np.allclose(end, steps[p])  # ends exactly on a lattice node
        assert math.isclose(math.cos(g.tangents[-1] - h1 * math.pi / 4), 1.0, abs_tol=1e-9)
        assert math.isclose(math.cos(g.tangents[0] - h0 * math.pi / 4), 1.0, abs_tol=1e-9)
        assert g.length > float(np.hypot(*g.polyline[-1]))  # a curve is longer than its chord
    cardinal_left = (t.kind == ARC) & (t.start_heading == 0) & (t.end_heading == 1)
    assert steps[cardinal_left][0].tolist() == [2, 1]


def test_turning_speed_cap_and_rotation_in_place() -> None:
    cfg = LatticeConfig(speeds_mps=(0.0, 0.5, 1.0, 1.5), max_turn_speed_mps=1.0, rotate_rad_s=0.5)
    t = lattice_primitives(cfg)
    assert set(t.start_speed[t.kind == ARC].tolist()) == {1, 2}
    rot = t.kind == ROTATE
    assert set(t.start_speed[rot].tolist()) == {0} and rot.sum() == 16
    assert np.allclose(t.duration[rot], (math.pi / 4) / 0.5)
    assert np.isnan(t.sample_tangent[rot]).all()
    no_rot = lattice_primitives(LatticeConfig(rotate_rad_s=0.0))
    assert not (no_rot.kind == ROTATE).any()


def test_feature_samples_end_at_the_motion_end() -> None:
    t = lattice_primitives(LatticeConfig(feature_samples=4))
    assert t.sample_xy.shape[1:] == (4, 2)
    straight = np.nonzero(t.kind == STRAIGHT)[0][0]
    assert np.allclose(t.sample_xy[straight, :, 0], [0.125, 0.25, 0.375, 0.5])


def test_roadmap_has_one_parallel_move_per_speed() -> None:
    t = roadmap_primitives(RoadmapConfig(step_m=1.0, speeds_mps=(0.5, 1.0)))
    assert t.count == 16 and set(t.kind.tolist()) == {MOVE}
    east = t.geometry == 0
    assert sorted(t.duration[east].tolist()) == [1.0, 2.0]


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"speeds_mps": (0.0, 1.0)}, "speeds_mps"),
        ({"speeds_mps": (0.5, 1.0, 1.5)}, "speeds_mps"),
        ({"speeds_mps": (0.0, 1.0, 1.0)}, "speeds_mps"),
        ({"step_m": 0.0}, "step_m"),
        ({"footprint_radius_m": -1.0}, "footprint_radius_m"),
        ({"max_turn_speed_mps": 0.1}, "max_turn_speed_mps"),
        ({"feature_samples": 0}, "feature_samples"),
    ],
)
def test_invalid_lattice_configuration(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(InvalidInput) as err:
        LatticeConfig(**kwargs)  # type: ignore[arg-type]
    assert err.value.field == field
