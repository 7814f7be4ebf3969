import copy
import itertools
from typing import Any

import pytest

from shared.errors import InvalidInput
from shared.rules.geojson import GEOJSON_FORMAT, spec_from_geojson, spec_to_geojson
from shared.rules.model import RuleKind

SQUARE = [[0, 0], [4, 0], [4, 2], [0, 2], [0, 0]]


def feature(kind: str, coords: Any = SQUARE, fid: Any = None, **props: Any) -> dict[str, Any]:
    f: dict[str, Any] = {
        "type": "Feature",
        "geometry": {"type": "Polygon", "coordinates": [coords]},
        "properties": {"kind": kind, **props},
    }
    if fid is not None:
        f["id"] = fid
    return f


def collection(*features: dict[str, Any]) -> dict[str, Any]:
    return {"type": "FeatureCollection", "name": "site", "features": list(features)}


def test_every_kind_round_trips() -> None:
    doc = collection(
        feature("avoid_zone", fid="a", name="Break area"),
        feature("speed_limit_zone", fid="s", max_speed=0.5),
        feature("one_way_road", fid="r", direction=[2, 0]),
        feature("two_way_road", fid=7, direction=[0, -1]),
    )
    spec = spec_from_geojson(doc, bounds=(0, 0, 10, 10))
    assert [r.kind for r in spec.rules] == list(RuleKind)
    assert spec.rules[2].direction == (1.0, 0.0)  # normalised
    assert spec.rules[3].rule_id == "7" and spec.rules[1].max_speed == 0.5
    again = spec_from_geojson(spec_to_geojson(spec))
    assert spec_to_geojson(again) == spec_to_geojson(spec)
    assert again.rules[0].polygon.equals(spec.rules[0].polygon)


def test_clockwise_rings_and_holes_are_accepted_and_written_counter_clockwise() -> None:
    hole = [[1, 0.5], [2, 0.5], [2, 1.5], [1, 1.5], [1, 0.5]]
    doc = collection(
        {
            "type": "Feature",
            "properties": {"kind": "avoid_zone"},
            "geometry": {"type": "Polygon", "coordinates": [SQUARE[::-1], hole]},
        }
    )
    spec = spec_from_geojson(doc)
    assert spec.rules[0].polygon.area == pytest.approx(7.0)
    out = spec_to_geojson(spec)["features"][0]["geometry"]["coordinates"]
    ring = out[0]
    signed = sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in itertools.pairwise(ring))
    assert signed > 0 and len(out) == 2


BOWTIE = [[0, 0], [2, 2], [2, 0], [0, 2], [0, 0]]


@pytest.mark.parametrize(
    ("mutate", "field", "expected"),
    [
        (lambda f: f["properties"].update(kind="no_go"), "features[1].properties.kind", "avoid_zone"),
        (lambda f: f.update(geometry={"type": "Point", "coordinates": [1, 1]}), "features[1].geometry.type", "Polygon"),
        (lambda f: f["geometry"].update(coordinates=[BOWTIE]), "features[1].geometry.coordinates", "simple polygon"),
        (
            lambda f: f["geometry"].update(coordinates=[[[0, 0], [1, 1], [2, 2], [0, 0]]]),
            "features[1].geometry.coordinates",
            "positive area",
        ),
        (lambda f: f["geometry"].update(coordinates=[]), "features[1].geometry.coordinates", "non-empty"),
        (
            lambda f: f["geometry"].update(coordinates=[[[0, 0], [4, 0], [4, 2], [0, 2]]]),
            "features[1].geometry.coordinates[0]",
            "closed",
        ),
        (
            lambda f: f["geometry"].update(coordinates=[[[0, 0], [4, "a"], [4, 2], [0, 0]]]),
            "features[1].geometry.coordinates[0][1]",
            "finite",
        ),
        (
            lambda f: f["geometry"].update(coordinates=[[[50, 50], [54, 50], [54, 52], [50, 50]]]),
            "features[1].geometry",
            "overlaps the map",
        ),
        (
            lambda f: f["properties"].update(kind="one_way_road", direction=[0, 0]),
            "features[1].properties.direction",
            "non-zero",
        ),
        (lambda f: f["properties"].update(kind="one_way_road"), "features[1].properties.direction", "direction"),
        (
            lambda f: f["properties"].update(kind="speed_limit_zone", max_speed=0),
            "features[1].properties.max_speed",
            "positive",
        ),
        (
            lambda f: f["properties"].update(kind="speed_limit_zone", max_speed="fast"),
            "features[1].properties.max_speed",
            "positive",
        ),
        (lambda f: f.update(properties=None), "features[1].properties", "kind"),
        (lambda f: f.update(type="Thing"), "features[1].type", "Feature"),
        (lambda f: f.update(id="a"), "features[1].id", "not used before"),
        (lambda f: f["properties"].update(name=3), "features[1].properties.name", "string"),
    ],
)
def test_invalid_features_are_refused_naming_index_and_field(mutate: Any, field: str, expected: str) -> None:
    bad = feature("avoid_zone")
    mutate(bad)
    doc = collection(feature("avoid_zone", fid="a"), copy.deepcopy(bad))
    with pytest.raises(InvalidInput) as err:
        spec_from_geojson(doc, bounds=(0, 0, 10, 10))
    assert err.value.field == field
    assert expected in err.value.expected


@pytest.mark.parametrize("doc", [[], {"type": "Feature"}, {"type": "FeatureCollection", "features": {}}])
def test_not_a_feature_collection(doc: Any) -> None:
    with pytest.raises(InvalidInput):
        spec_from_geojson(doc)


def test_rules_are_written_with_their_format_and_read_without_one_as_format_1() -> None:
    doc = collection(feature("avoid_zone", fid="a"))
    assert "prefleet_format" not in doc  # as a GeoJSON editor writes it
    spec = spec_from_geojson(doc)
    written = spec_to_geojson(spec)
    assert written["prefleet_format"] == GEOJSON_FORMAT
    assert spec_from_geojson(written) == spec


def test_rules_of_a_newer_format_are_refused_naming_it_not_read_without_their_new_properties() -> None:
    newer = {**collection(feature("avoid_zone", fid="a", hours="22-06")), "prefleet_format": GEOJSON_FORMAT + 1}
    with pytest.raises(InvalidInput) as err:
        spec_from_geojson(newer)  # before: read, its rule's hours dropped without a word
    assert err.value.field == "prefleet_format"
    assert f"1 to {GEOJSON_FORMAT}" in err.value.message and "newer prefleet" in err.value.message


@pytest.mark.parametrize("bad", [0, True, "1", None, 1.5])
def test_a_rules_format_that_is_no_format_version_is_refused(bad: Any) -> None:
    with pytest.raises(InvalidInput) as err:
        spec_from_geojson({**collection(feature("avoid_zone")), "prefleet_format": bad})
    assert err.value.field == "prefleet_format" and "newer" not in err.value.message
