"""A speed mask that limits no speed is refused, not read as a site without speed limits.

The depot's keep-out mask (``mode: trinary``, cells 0 or 100) and its base map given as a speed
mask, or a scale mask whose free cells are all 0, give no speed zone: the import names the
field and says what a SpeedFilter mask is. The depot's speed mask still gives its zones.
"""

from __future__ import annotations

import numpy as np
import pytest

from shared.errors import InvalidInput
from shared.maps.grid import OccupancyGrid
from shared.maps.ros import load_ros_map
from shared.rules.model import RuleKind
from shared.sites.depot import DEPOT_DIR
from shared.sites.nav2 import nav2_site, speed_rules


@pytest.fixture(scope="module")
def base() -> OccupancyGrid:
    return load_ros_map(DEPOT_DIR / "depot.yaml")


@pytest.mark.parametrize(
    ("mask", "got"),
    [("depot_keepout.yaml", "'a trinary mask (values 0,100), like a keep-out mask'"), ("depot.yaml", "'values 0'")],
)
def test_a_trinary_mask_given_as_speed_mask_is_refused_by_name(base: OccupancyGrid, mask: str, got: str) -> None:
    with pytest.raises(InvalidInput) as err:
        nav2_site(base, speed=load_ros_map(DEPOT_DIR / mask), speed_field="--speed")
    assert err.value.field == "--speed"
    assert err.value.expected is not None and "SpeedFilter mask" in err.value.expected
    assert "mode: scale" in err.value.expected and "1..99" in err.value.expected
    assert err.value.got == got


def test_a_scale_mask_with_no_limit_on_free_cells_is_refused(base: OccupancyGrid) -> None:
    speed = load_ros_map(DEPOT_DIR / "depot_speed.yaml")
    cells = np.where((base.cells >= 0) & (base.cells < 50), 0, speed.cells).astype(np.int8)  # limits only on walls
    with pytest.raises(InvalidInput) as err:
        speed_rules(base, OccupancyGrid(cells, speed.resolution, speed.origin), 1.5)
    assert err.value.field == "speed" and err.value.got == "'values 0'"


def test_the_depot_speed_mask_still_gives_its_zones(base: OccupancyGrid) -> None:
    _, spec = nav2_site(base, speed=load_ros_map(DEPOT_DIR / "depot_speed.yaml"), speed_field="--speed")
    assert spec.rules and {r.kind for r in spec.rules} == {RuleKind.SPEED_LIMIT_ZONE}
    assert sorted({r.max_speed for r in spec.rules}) == [0.75, 1.125]
