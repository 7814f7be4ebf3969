"""Specifications as GeoJSON FeatureCollections (RFC 7946 geometry, map-frame metres).

::

    {"type": "FeatureCollection", "name": "site-a",
     "features": [
       {"type": "Feature", "id": "aisle-1",
        "geometry": {"type": "Polygon", "coordinates": [[[0,0],[10,0],[10,2],[0,2],[0,0]]]},
        "properties": {"kind": "one_way_road", "direction": [1, 0], "name": "Aisle 1"}}]}

Properties: ``kind`` (avoid_zone | speed_limit_zone | one_way_road | two_way_road),
``direction`` [dx, dy] for roads, ``max_speed`` (m/s) for speed-limit zones, optional
``name``. Every refusal names the feature index and the field.

``prefleet_format`` (a foreign member of the collection, RFC 7946 section 6.1) is the document's
format version, written by :func:`spec_to_geojson`: a document of a newer format (a newer
prefleet's rules, whose new properties this one would drop) is refused naming it and the
formats this prefleet reads; a document without it (every GeoJSON editor's) is of format 1.

Size limits (:mod:`shared.limits`): at most ``rules`` features, ``vertices`` positions per
polygon and ``spec_vertices`` in all, nesting at most ``geojson_depth`` deep; coordinates
within +-10^7 m, ids and names at most 200 characters.
"""

from __future__ import annotations

import math
from typing import Any, TypeGuard

import shapely
from shapely.geometry import Polygon, box

from shared.errors import InvalidInput
from shared.formats import unreadable_format
from shared.limits import DEFAULT_LIMITS, Limits, at_most, check_document
from shared.rules.model import Rule, RuleKind, Spec

GEOJSON_FORMAT = 1  # the ``prefleet_format`` of the rules' GeoJSON this prefleet writes and reads (up to)

MAX_COORDINATE_M = 1e7
MAX_TEXT = 200


def _finite(v: object) -> TypeGuard[float]:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _coordinate(v: object) -> bool:
    return _finite(v) and abs(v) <= MAX_COORDINATE_M


def _coords(field: str, ring: object) -> list[tuple[float, float]]:
    if not isinstance(ring, list) or len(ring) < 4:
        raise InvalidInput(field, "a closed linear ring of at least 4 positions")
    pts: list[tuple[float, float]] = []
    for j, pos in enumerate(ring):
        ok = isinstance(pos, list) and len(pos) in (2, 3)
        ok = ok and all(_coordinate(v) for v in pos)
        if not ok:
            raise InvalidInput(
                f"{field}[{j}]", f"a position [x, y] of finite numbers within +-{MAX_COORDINATE_M:g} m", pos
            )
        pts.append((float(pos[0]), float(pos[1])))
    if pts[0] != pts[-1]:
        raise InvalidInput(field, "a closed ring (first position equal to the last)")
    return pts


def _polygon(field: str, geometry: object, max_vertices: int) -> Polygon:
    if not isinstance(geometry, dict):
        raise InvalidInput(field, "a GeoJSON geometry object")
    gtype = geometry.get("type")
    if gtype != "Polygon":
        raise InvalidInput(f"{field}.type", "Polygon", gtype)
    rings = geometry.get("coordinates")
    if not isinstance(rings, list) or not rings:
        raise InvalidInput(f"{field}.coordinates", "a non-empty list of linear rings")
    sizes = [len(r) if isinstance(r, list) else 0 for r in rings]
    at_most(f"{field}.coordinates", "positions in one polygon", sum(sizes), max_vertices)
    shell = _coords(f"{field}.coordinates[0]", rings[0])
    holes = [_coords(f"{field}.coordinates[{k}]", r) for k, r in enumerate(rings[1:], start=1)]
    poly = Polygon(shell, holes)
    if poly.is_valid and poly.area > 0.0:
        return poly
    if shapely.make_valid(poly).area > 0.0:  # a bow-tie or crossing rings: area, but not simple
        raise InvalidInput(
            f"{field}.coordinates", "a simple polygon (no self-intersections)", shapely.is_valid_reason(poly)
        )
    raise InvalidInput(f"{field}.coordinates", "a polygon with positive area", "empty or degenerate")


def _direction(field: str, value: object) -> tuple[float, float]:
    if not (isinstance(value, list) and len(value) == 2 and all(_coordinate(v) for v in value)):
        raise InvalidInput(field, f"a direction [dx, dy] of two numbers within +-{MAX_COORDINATE_M:g}", value)
    norm = math.hypot(value[0], value[1])
    if norm < 1e-9:
        raise InvalidInput(field, "a non-zero direction vector", value)
    return (value[0] / norm, value[1] / norm)


def rule_from_feature(
    index: int,
    feature: object,
    bounds: tuple[float, float, float, float] | None,
    limits: Limits = DEFAULT_LIMITS,
) -> Rule:
    """Validate one GeoJSON Feature and turn it into a :class:`Rule`."""
    f = f"features[{index}]"
    if not isinstance(feature, dict) or feature.get("type") != "Feature":
        raise InvalidInput(f"{f}.type", "Feature")
    props = feature.get("properties")
    if not isinstance(props, dict):
        raise InvalidInput(f"{f}.properties", "an object with a 'kind'")
    try:
        kind = RuleKind(str(props.get("kind")))
    except ValueError as exc:
        raise InvalidInput(
            f"{f}.properties.kind", "one of " + ", ".join(k.value for k in RuleKind), props.get("kind")
        ) from exc
    polygon = _polygon(f"{f}.geometry", feature.get("geometry"), limits.vertices)
    if bounds is not None and not polygon.intersects(box(*bounds)):
        raise InvalidInput(f"{f}.geometry", f"a polygon that overlaps the map {bounds}", "wholly outside")
    rid = feature.get("id", props.get("id", f"rule-{index}"))
    if not isinstance(rid, str | int) or isinstance(rid, bool) or not 0 < len(str(rid)) <= MAX_TEXT:
        raise InvalidInput(f"{f}.id", f"a non-empty string or integer of at most {MAX_TEXT} characters", rid)
    name = props.get("name", "")
    if not isinstance(name, str) or len(name) > MAX_TEXT:
        raise InvalidInput(f"{f}.properties.name", f"a string of at most {MAX_TEXT} characters", name)
    direction = None
    max_speed = None
    if kind in (RuleKind.ONE_WAY_ROAD, RuleKind.TWO_WAY_ROAD):
        direction = _direction(f"{f}.properties.direction", props.get("direction"))
    if kind is RuleKind.SPEED_LIMIT_ZONE:
        v = props.get("max_speed")
        if not _finite(v) or not 0 < v <= 100:
            raise InvalidInput(f"{f}.properties.max_speed", "a positive speed limit in m/s (at most 100)", v)
        max_speed = float(v)
    return Rule(str(rid), kind, polygon, direction, max_speed, name)


def spec_from_geojson(
    doc: object, *, bounds: tuple[float, float, float, float] | None = None, limits: Limits = DEFAULT_LIMITS
) -> Spec:
    """Validate a FeatureCollection; ``bounds`` (xmin, ymin, xmax, ymax) refuses rules off the map."""
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise InvalidInput(
            "type", "FeatureCollection", doc.get("type") if isinstance(doc, dict) else type(doc).__name__
        )
    version = doc.get("prefleet_format", GEOJSON_FORMAT)
    why = unreadable_format("rules", version, GEOJSON_FORMAT)
    if why is not None:
        raise InvalidInput("prefleet_format", why, version)
    check_document(doc, max_depth=limits.geojson_depth, max_chars=limits.string_chars, field="geojson")
    features = doc.get("features")
    if not isinstance(features, list):
        raise InvalidInput("features", "a list of Feature objects")
    at_most("features", "rules", len(features), limits.rules)
    rules = [rule_from_feature(i, feat, bounds, limits) for i, feat in enumerate(features)]
    total = sum(len(r.polygon.exterior.coords) + sum(len(h.coords) for h in r.polygon.interiors) for r in rules)
    at_most("features", "polygon positions in all", total, limits.spec_vertices)
    seen: dict[str, int] = {}
    for i, r in enumerate(rules):
        if r.rule_id in seen:
            raise InvalidInput(f"features[{i}].id", f"an id not used before (features[{seen[r.rule_id]}])", r.rule_id)
        seen[r.rule_id] = i
    name = doc.get("name", "spec")
    return Spec(tuple(rules), name if isinstance(name, str) else "spec")


def _ring(coords: Any) -> list[list[float]]:
    return [[float(x), float(y)] for x, y in coords]


def rule_to_feature(rule: Rule) -> dict[str, Any]:
    props: dict[str, Any] = {"kind": rule.kind.value}
    if rule.name:
        props["name"] = rule.name
    if rule.direction is not None:
        props["direction"] = [rule.direction[0], rule.direction[1]]
    if rule.max_speed is not None:
        props["max_speed"] = rule.max_speed
    poly = shapely.geometry.polygon.orient(rule.polygon, sign=1.0)  # RFC 7946: exterior counter-clockwise
    rings = [_ring(poly.exterior.coords), *(_ring(h.coords) for h in poly.interiors)]
    return {
        "type": "Feature",
        "id": rule.rule_id,
        "geometry": {"type": "Polygon", "coordinates": rings},
        "properties": props,
    }


def spec_to_geojson(spec: Spec) -> dict[str, Any]:
    """The FeatureCollection of a specification (inverse of :func:`spec_from_geojson`)."""
    return {
        "type": "FeatureCollection",
        "name": spec.name,
        "prefleet_format": GEOJSON_FORMAT,
        "features": [rule_to_feature(r) for r in spec.rules],
    }
