"""HTTP cases made by mutating one field of a valid request of every endpoint, and bad GeoJSON.

Each field gets values of the wrong type, out of range, non-finite, too large or a lone
surrogate; each required field is left out once; each body is also sent garbled. The GeoJSON
cases are sent both as a new specification and as a new version of one.
"""

from __future__ import annotations

from typing import Any

from tests.integration.bad_cases.common import BIG, GEO, SURROGATE, TASK, HttpCase, collection, dump, feature, square

# endpoint -> (method, path, valid body, {field: kind}, required fields); answers by an operator
ROLE_OF = {"answer": "operator"}
TEMPLATES: dict[str, tuple[str, str, dict[str, Any], dict[str, str], tuple[str, ...]]] = {
    "spec-create": (
        "POST",
        "/specs",
        {"spec_id": "fresh", "map_hash": "{H}", "geojson": GEO, "message": "m"},
        {"spec_id": "str", "map_hash": "str", "geojson": "dict", "message": "str", "lattice": "dict"},
        ("spec_id", "map_hash", "geojson"),
    ),
    "spec-version": (
        "POST",
        "/specs/wh/versions",
        {"base_version": 9, "geojson": GEO, "message": "m"},
        {"base_version": "int", "geojson": "dict", "message": "str", "lattice": "dict"},
        ("base_version", "geojson"),
    ),
    "spec-revert": (
        "POST",
        "/specs/wh/revert",
        {"to_version": 99},
        {"to_version": "int", "message": "str"},
        ("to_version",),
    ),
    "assign": (
        "PUT",
        "/fleet/assignments",
        {"assignments": [{"robot_id": "robot-5", "spec_id": "wh", "task": TASK}]},
        {"assignments": "list"},
        ("assignments",),
    ),
    "plan": (
        "POST",
        "/plan",
        {"spec_id": "wh", "tasks": [TASK], "version": 1},
        {
            "spec_id": "str",
            "version": "int",
            "tasks": "list",
            "weights": "list",
            "robot_type": "str",
            "control_set": "choice",
        },
        ("spec_id", "tasks"),
    ),
    "plan-compare": (
        "POST",
        "/plan/compare",
        {"spec_id": "wh", "tasks": [TASK], "robot_type": "tugger", "version": 1},
        {
            "spec_id": "str",
            "version": "int",
            "robot_type": "str",
            "style_version": "int",
            "tasks": "list",
            "weights": "list",
        },
        ("spec_id", "robot_type", "tasks"),
    ),
    "style-put": (
        "PUT",
        "/robot-types/tugger/style",
        {"style": {"version": 1}, "message": "m", "base_version": 99},
        {"style": "dict", "message": "str", "base_version": "int"},
        ("style",),
    ),
    "session": (
        "POST",
        "/sessions",
        {"spec_id": "wh", "tasks": [TASK], "strategy": "random", "budget": 3, "session_id": "fresh"},
        {
            "session_id": "str",
            "spec_id": "str",
            "spec_version": "int",
            "tasks": "list",
            "robots": "dict",
            "strategy": "choice",
            "policy": "choice",
            "subset": "int",
            "budget": "int",
            "seed": "int",
            "p_hat": "float",
            "eps": "float",
            "robot_type": "str",
        },
        ("spec_id", "tasks"),
    ),
    "answer": (
        "POST",
        "/sessions/s1/answers",
        {"iteration": 2, "choice": "a"},
        {"iteration": "int", "choice": "choice"},
        ("iteration", "choice"),
    ),
    "pois": (
        "PUT",
        "/maps/{H}/points-of-interest",
        {"points_of_interest": [{"name": "dock-a", "x": 1.0, "y": 1.0}], "zzz-valid-is-never-sent": 0},
        {"points_of_interest": "list"},
        ("points_of_interest",),
    ),
    "generate": (
        "POST",
        "/maps/generate",
        {"seed": 5, "width_m": 36, "height_m": 24},
        {"seed": "int", "width_m": "float", "height_m": "float", "lattice": "dict"},
        (),
    ),
}
# The valid templates above are made harmless where one mutation might otherwise succeed: the
# version and revert bodies name versions that do not exist (their mutations are refused
# before that), and only refusals are generated.
NOT_FINITE = float("inf")
BAD: dict[str, list[tuple[str, Any, int]]] = {
    "str": [("int", 12, 422), ("list", ["x"], 422), ("map", {"k": "v"}, 422), ("long", BIG, 413)],
    "int": [
        ("word", "one", 422),
        ("fraction", 1.5, 422),
        ("negative", -7, 422),
        ("over-2^64", 2**70, 422),
        ("list", [1], 422),
        ("infinite", NOT_FINITE, 422),
    ],
    "float": [("word", "fast", 422), ("list", [1.0], 422), ("map", {"a": 1}, 422), ("infinite", NOT_FINITE, 422)],
    "list": [("string", "x", 422), ("map", {"a": 1}, 422), ("number", 5, 422), ("nulls", [None], 422)],
    "dict": [("string", "x", 422), ("list", [], 422), ("number", 5, 422)],
    "choice": [("unknown", "magic", 422), ("number", 3, 422)],
}


def field_cases() -> list[HttpCase]:
    out: list[HttpCase] = []
    for name, (method, path, valid, fields, required) in TEMPLATES.items():
        role = ROLE_OF.get(name, "fleet-manager")
        for f, kind in fields.items():
            for label, value, status in BAD[kind]:
                body = dump({**valid, f: value})
                out.append(HttpCase(f"{name}-{f}-{label}", method, path, status, content=body, role=role))
            surrogate = dump({**valid, f: SURROGATE})
            out.append(HttpCase(f"{name}-{f}-surrogate", method, path, 422, content=surrogate, role=role))
        for f in required:
            missing = {k: v for k, v in valid.items() if k != f}
            out.append(HttpCase(f"{name}-no-{f}", method, path, 422, json=missing, role=role))
        out.append(HttpCase(f"{name}-extra-field", method, path, 422, json={**valid, "zzz": 1}, role=role))
        for label, raw, status in (
            ("not-json", b"{nope", 422),
            ("nan", b'{"a": NaN}', 422),
            ("array", b"[]", 422),
            ("null", b"null", 422),
            ("deep", b"[" * 40 + b"]" * 40, 422),
            ("very-deep", b"[" * 5000 + b"]" * 5000, 422),
            ("latin-1", '{"message": "café"}'.encode("latin-1"), 422),
            ("huge", b'{"message": "' + b"y" * (5 * 2**20) + b'"}', 413),
        ):
            out.append(HttpCase(f"{name}-body-{label}", method, path, status, content=raw, role=role))
    return out


def geojson_cases() -> list[HttpCase]:
    deep: Any = "v"
    for _ in range(400):
        deep = {"n": deep}
    medium: Any = "v"
    for _ in range(15):
        medium = [medium]
    many = [[float(i % 7), float(i // 7 % 7)] for i in range(10_001)]
    geos: list[tuple[str, Any, int]] = [
        ("not-a-collection", {"type": "Feature"}, 422),
        ("features-not-list", {"type": "FeatureCollection", "features": {}}, 422),
        ("feature-not-object", collection(5), 422),
        ("unknown-kind", collection(feature("no_parking")), 422),
        ("no-properties", collection({"type": "Feature", "geometry": {"type": "Polygon"}}), 422),
        ("point", collection({**feature(), "geometry": {"type": "Point", "coordinates": [1, 1]}}), 422),
        ("bow-tie", collection(feature(coords=[[[0, 0], [2, 2], [2, 0], [0, 2], [0, 0]]])), 422),
        ("open-ring", collection(feature(coords=[[[0, 0], [2, 0], [2, 2], [0, 2]]])), 422),
        ("three-positions", collection(feature(coords=[[[0, 0], [2, 0], [0, 0]]])), 422),
        ("flat", collection(feature(coords=[[[0, 0], [1, 0], [2, 0], [0, 0]]])), 422),
        ("string-coordinate", collection(feature(coords=[[["0", 0], [2, 0], [2, 2], [0, 0]]])), 422),
        ("huge-coordinate", collection(feature(coords=square(1e308, 1e308))), 422),
        ("far-coordinate", collection(feature(coords=square(2e7, 0))), 422),
        ("off-the-map", collection(feature(coords=square(5000, 5000))), 422),
        ("ring-of-numbers", collection(feature(coords=[1, 2, 3, 4])), 422),
        ("empty-rings", collection(feature(coords=[])), 422),
        ("bad-hole", collection(feature(coords=[*square(), [[9, 9], [9, 9], [9, 9]]])), 422),
        ("too-many-vertices", collection(feature(coords=[[*many, many[0]]])), 413),
        ("too-many-rules", collection(*[feature() for _ in range(2001)]), 413),
        ("road-no-direction", collection(feature("one_way_road")), 422),
        ("road-zero-direction", collection(feature("one_way_road", direction=[0, 0])), 422),
        ("road-huge-direction", collection(feature("one_way_road", direction=[1e308, 1e308])), 422),
        ("speed-negative", collection(feature("speed_limit_zone", max_speed=-1)), 422),
        ("speed-string", collection(feature("speed_limit_zone", max_speed="fast")), 422),
        ("speed-absurd", collection(feature("speed_limit_zone", max_speed=1e9)), 422),
        ("duplicate-ids", collection({**feature(), "id": "a"}, {**feature(), "id": "a"}), 422),
        ("id-list", collection({**feature(), "id": ["a"]}), 422),
        ("id-long", collection({**feature(), "id": "i" * 300}), 422),
        ("id-bool", collection({**feature(), "id": True}), 422),
        ("name-number", collection(feature(name=5)), 422),
        ("name-long", collection(feature(name="n" * 300)), 422),
        ("properties-400-deep", collection(feature(extra=deep)), 422),
        ("properties-15-deep", collection(feature(extra=medium)), 422),
        ("property-surrogate", collection(feature(extra=SURROGATE)), 422),
        ("property-long", collection(feature(extra=BIG)), 413),
    ]
    out = []
    for label, geo, status in geos:
        create = {"spec_id": "fresh", "map_hash": "{H}", "geojson": geo}
        out.append(HttpCase(f"geojson-create-{label}", "POST", "/specs", status, content=dump(create)))
        edit = {"base_version": 1, "geojson": geo}
        out.append(HttpCase(f"geojson-version-{label}", "POST", "/specs/wh/versions", status, content=dump(edit)))
    return out
