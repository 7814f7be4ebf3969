"""The bad-input corpus: requests prefleet must refuse, each with the status it must answer.

Cases are data: ``HttpCase`` (method, path, body or files, who asks, expected status) and
``BusCase`` (key, raw payload, expected error code). Most JSON cases are made by mutating one
field of a valid request of every endpoint with values of the wrong type, out of range,
non-finite, too large, or with lone surrogates; the rest are hand-written GeoJSON, map files,
fleet documents and session requests. ``{H}``, ``{P0}``, ``{P1}`` in bodies stand for the map
hash and two points of interest of the test site (filled in by the test).
"""

from __future__ import annotations

import json
import struct
import zlib
from dataclasses import dataclass, field
from typing import Any

import msgpack

from shared.contracts.base import pack

BIG = "x" * 20_000  # over the string limit (10,000): 413
SURROGATE = "\ud800"  # json.dumps writes it as the escape \ud800


@dataclass(frozen=True)
class HttpCase:
    id: str
    method: str
    path: str
    status: int
    json: Any = None
    content: bytes | None = None
    files: list[tuple[str, tuple[str, bytes]]] | None = None
    data: dict[str, str] | None = None
    role: str = "fleet-manager"
    headers: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class BusCase:
    id: str
    service: str
    op: str
    payload: bytes
    code: str = "invalid_input"


def square(x: float = 2.0, y: float = 2.0, s: float = 2.0) -> list[list[list[float]]]:
    return [[[x, y], [x + s, y], [x + s, y + s], [x, y + s], [x, y]]]


def feature(kind: str = "avoid_zone", coords: Any = None, **props: Any) -> dict[str, Any]:
    geometry = {"type": "Polygon", "coordinates": square() if coords is None else coords}
    return {"type": "Feature", "properties": {"kind": kind, **props}, "geometry": geometry}


def collection(*features: Any, **extra: Any) -> dict[str, Any]:
    return {"type": "FeatureCollection", "features": list(features), **extra}


GEO = collection(feature())
TASK = {"from": "{P0}", "to": "{P1}"}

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


def _dump(body: Any) -> bytes:
    return json.dumps(body, allow_nan=True).encode()  # inf as Infinity: the guard refuses it


def field_cases() -> list[HttpCase]:
    out: list[HttpCase] = []
    for name, (method, path, valid, fields, required) in TEMPLATES.items():
        role = ROLE_OF.get(name, "fleet-manager")
        for f, kind in fields.items():
            for label, value, status in BAD[kind]:
                body = _dump({**valid, f: value})
                out.append(HttpCase(f"{name}-{f}-{label}", method, path, status, content=body, role=role))
            surrogate = _dump({**valid, f: SURROGATE})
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
        out.append(HttpCase(f"geojson-create-{label}", "POST", "/specs", status, content=_dump(create)))
        edit = {"base_version": 1, "geojson": geo}
        out.append(HttpCase(f"geojson-version-{label}", "POST", "/specs/wh/versions", status, content=_dump(edit)))
    return out


def _png(width: int, height: int) -> bytes:
    """A valid PNG header for a ``width`` x ``height`` grey image with a tiny (bogus) raster."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b"")
    )


def _yaml(image: str = "m.pgm", **extra: Any) -> bytes:
    doc = {"image": image, "resolution": 0.5, "origin": [0.0, 0.0, 0.0], **extra}
    return "\n".join(f"{k}: {json.dumps(v)}" for k, v in doc.items()).encode()


PGM = b"P5\n4 3\n255\n" + bytes(range(12))
BOMB = (
    b'a: &a ["l","l","l","l","l","l","l","l","l"]\nb: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]\n'
    b"c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]\nd: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]\n"
    b"e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]\nf: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]\nimage: *f\nresolution: 0.5\n"
)


def file_cases() -> list[HttpCase]:
    def up(label: str, status: int, *files: tuple[str, bytes], data: dict[str, str] | None = None) -> HttpCase:
        return HttpCase(f"map-{label}", "POST", "/maps", status, files=[("files", f) for f in files], data=data)

    return [
        up("no-files", 422),
        up("text-file", 422, ("notes.txt", b"hello")),
        up("two-yamls", 422, ("a.yaml", _yaml()), ("b.yaml", _yaml()), ("m.pgm", PGM)),
        up("image-not-uploaded", 422, ("m.yaml", _yaml())),
        up("image-etc-shadow", 422, ("m.yaml", _yaml("/etc/shadow")), ("m.pgm", PGM)),
        up("image-parent-folder", 422, ("m.yaml", _yaml("../m.pgm")), ("m.pgm", PGM)),
        up("image-library-png", 422, ("m.yaml", _yaml("/usr/share/pixmaps/debian-logo.png")), ("m.pgm", PGM)),
        up("yaml-alias-bomb", 422, ("m.yaml", BOMB), ("m.pgm", PGM)),
        up("yaml-too-big", 413, ("m.yaml", _yaml() + b"\n#" + b"c" * 70_000), ("m.pgm", PGM)),
        up("yaml-not-utf8", 422, ("m.yaml", "image: é.pgm".encode("latin-1")), ("m.pgm", PGM)),
        up("yaml-a-list", 422, ("m.yaml", b"- 1\n- 2\n"), ("m.pgm", PGM)),
        up("yaml-syntax", 422, ("m.yaml", b"image: [unclosed\n"), ("m.pgm", PGM)),
        up("yaml-resolution-zero", 422, ("m.yaml", _yaml(resolution=0)), ("m.pgm", PGM)),
        up("yaml-resolution-word", 422, ("m.yaml", _yaml(resolution="fine")), ("m.pgm", PGM)),
        up("yaml-origin-short", 422, ("m.yaml", _yaml(origin=[0, 0])), ("m.pgm", PGM)),
        up("yaml-origin-rotated", 422, ("m.yaml", _yaml(origin=[0, 0, 1.0])), ("m.pgm", PGM)),
        up("yaml-mode", 422, ("m.yaml", _yaml(mode="color")), ("m.pgm", PGM)),
        up("yaml-thresholds", 422, ("m.yaml", _yaml(free_thresh=0.9, occupied_thresh=0.1)), ("m.pgm", PGM)),
        up("yaml-negate", 422, ("m.yaml", _yaml(negate=2)), ("m.pgm", PGM)),
        up("pgm-magic", 422, ("m.yaml", _yaml()), ("m.pgm", b"P6\n1 1\n255\n\0")),
        up("pgm-short-raster", 422, ("m.yaml", _yaml()), ("m.pgm", b"P5\n4 4\n255\n\0\0")),
        up("pgm-plain-word", 422, ("m.yaml", _yaml()), ("m.pgm", b"P2\n2 1\n255\n1 x\n")),
        up("pgm-over-maxval", 422, ("m.yaml", _yaml()), ("m.pgm", b"P2\n2 1\n10\n1 11\n")),
        up("pgm-maxval-zero", 422, ("m.yaml", _yaml()), ("m.pgm", b"P2\n2 1\n0\n0 0\n")),
        up("pgm-huge-header", 413, ("m.yaml", _yaml()), ("m.pgm", b"P5\n70000 70000\n255\n\0")),
        up("pgm-plain-huge-header", 413, ("m.yaml", _yaml()), ("m.pgm", b"P2\n7000 7000\n255\n0 0 0\n")),
        up("png-bomb-header", 413, ("m.yaml", _yaml("m.png")), ("m.png", _png(7000, 7000))),
        up("png-truncated", 422, ("m.yaml", _yaml("m.png")), ("m.png", _png(4, 4)[:30])),
        up("png-not-png", 422, ("m.yaml", _yaml("m.png")), ("m.png", b"GIF89a" + bytes(20))),
        up("file-over-limit", 413, ("m.yaml", _yaml()), ("m.pgm", b"P5\n4 3\n255\n" + bytes(450_000))),
        up("movingai-header", 422, ("m.map", b"type grid\nheight 1\nwidth 1\nmap\n.\n")),
        up("movingai-rows", 422, ("m.map", b"type octile\nheight 3\nwidth 1\nmap\n.\n")),
        up("movingai-char", 422, ("m.map", b"type octile\nheight 1\nwidth 2\nmap\n.x\n")),
        up("movingai-huge", 413, ("m.map", b"type octile\nheight 90000\nwidth 90000\nmap\n.\n")),
        up("movingai-not-ascii", 422, ("m.map", "type octile\nheight 1\nwidth 1\nmap\né\n".encode())),
        up("resolution-zero", 422, ("m.map", b"type octile\nheight 1\nwidth 1\nmap\n.\n"), data={"resolution": "0"}),
        up("lattice-not-json", 422, ("m.map", b"type octile\nheight 1\nwidth 1\nmap\n.\n"), data={"lattice": "{"}),
        up("lattice-deep", 422, ("m.map", b"type octile\nheight 1\nwidth 1\nmap\n.\n"), data={"lattice": "[" * 3000}),
        up("lattice-negative-step", 422, ("m.map", b"x"), data={"lattice": '{"step_m": -1}'}),
        HttpCase("nav2-no-spec-id", "POST", "/imports/nav2", 422, files=[("map", ("m.yaml", _yaml()))]),
        HttpCase(
            "nav2-graph-deep",
            "POST",
            "/imports/nav2",
            422,
            files=[("map", ("m.yaml", _yaml())), ("map", ("m.pgm", PGM)), ("graph", ("g.json", b"[" * 3000))],
            data={"spec_id": "nav"},
        ),
        HttpCase(
            "nav2-graph-not-collection",
            "POST",
            "/imports/nav2",
            422,
            files=[("map", ("m.yaml", _yaml())), ("map", ("m.pgm", PGM)), ("graph", ("g.json", b"[1, 2]"))],
            data={"spec_id": "nav"},
        ),
        HttpCase(
            "nav2-bad-spec-id",
            "POST",
            "/imports/nav2",
            422,
            files=[("map", ("m.yaml", _yaml())), ("map", ("m.pgm", PGM))],
            data={"spec_id": "a b"},
        ),
    ]


def semantic_cases() -> list[HttpCase]:
    def session(label: str, status: int, role: str = "operator", **body: Any) -> HttpCase:
        valid = {"spec_id": "wh", "tasks": [TASK], "strategy": "random", "budget": 3}
        return HttpCase(f"new-session-{label}", "POST", "/sessions", status, json={**valid, **body}, role=role)

    def assign(label: str, status: int, assignments: Any) -> HttpCase:
        return HttpCase(f"assign-{label}", "PUT", "/fleet/assignments", status, json={"assignments": assignments})

    one = {"robot_id": "robot-5", "spec_id": "wh", "task": TASK}
    wall = {"robot_id": "robot-5", "spec_id": "wh", "task": {"start": {"x": -1, "y": -1}, "goal": {"x": 3, "y": 3}}}
    return [
        session("seed-negative", 422, seed=-1),
        session("no-rules", 422, spec_id="empty"),
        session("unknown-spec", 404, spec_id="nope"),
        session("unknown-version", 404, spec_version=99),
        session("policy-for-random", 422, policy="minSearch"),
        session("p-hat-half", 422, strategy="merr", p_hat=0.5),
        session("eps-negative", 422, strategy="deterministic", eps=-1.0),
        session("budget-zero", 422, budget=0),
        session("no-tasks", 422, tasks=[]),
        session("too-many-tasks", 413, tasks=[TASK] * 11),
        session("start-is-goal", 422, tasks=[{"from": "{P0}", "to": "{P0}"}]),
        session("unknown-poi", 422, tasks=[{"from": "nowhere", "to": "{P1}"}]),
        session("poi-and-pose", 422, tasks=[{"from": "{P0}", "to": "{P1}", "start": {"x": 1, "y": 1}}]),
        session("pose-far", 422, tasks=[{"start": {"x": 1e308, "y": 0}, "goal": {"x": 1, "y": 1}}]),
        session("duplicate-tasks", 422, tasks=[TASK, TASK]),
        session("robots-for-unknown-task", 403, robots={"zzz": ["robot-1"]}),
        session("robots-by-operator", 403, robots={"{P0}->{P1}": ["robot-1"]}),
        session("robots-bad-id", 422, role="fleet-manager", robots={"{P0}->{P1}": ["a b"]}),
        session("robots-unknown-task", 422, role="fleet-manager", robots={"zzz": ["robot-1"]}),
        session("robots-too-many", 413, role="fleet-manager", robots={"{P0}->{P1}": [f"r{i}" for i in range(65)]}),
        session(
            "robot-on-two-tasks",
            422,
            role="fleet-manager",
            tasks=[TASK, {"from": "{P1}", "to": "{P0}"}],
            robots={"{P0}->{P1}": ["robot-1"], "{P1}->{P0}": ["robot-1"]},
        ),
        session("robot-twice-on-a-task", 422, role="fleet-manager", robots={"{P0}->{P1}": ["robot-1", "robot-1"]}),
        session(  # the fleet document has robot-1 on {P0}->{P1}: the session would move it off its task
            "robot-of-another-fleet-task",
            422,
            role="fleet-manager",
            tasks=[{"from": "{P1}", "to": "{P0}"}],
            robots={"{P1}->{P0}": ["robot-1"]},
        ),
        session(  # session s2 holds robot-2 on {P1}->{P0} until it is accepted or closed
            "robot-held-by-another-session",
            409,
            role="fleet-manager",
            tasks=[{"from": "{P1}", "to": "{P0}"}],
            robots={"{P1}->{P0}": ["robot-2"]},
        ),
        session("same-id-other-parameters", 409, session_id="s1", budget=4),
        session("id-with-slash", 422, session_id="a/b"),
        session("by-viewer", 403, role="viewer"),
        HttpCase(
            "answer-not-pending",
            "POST",
            "/sessions/s1/answers",
            409,
            json={"iteration": 9, "choice": "a"},
            role="operator",
        ),
        HttpCase(
            "answer-other-choice",
            "POST",
            "/sessions/s1/answers",
            409,
            json={"iteration": 1, "choice": "b"},
            role="operator",
        ),
        HttpCase(
            "answer-unknown",
            "POST",
            "/sessions/nope/answers",
            404,
            json={"iteration": 1, "choice": "a"},
            role="operator",
        ),
        HttpCase("answer-by-manager", "POST", "/sessions/s1/answers", 403, json={"iteration": 2, "choice": "a"}),
        HttpCase("accept-unknown", "POST", "/sessions/nope/accept", 404),
        HttpCase("accept-stale-preview", "POST", "/sessions/s1/accept", 409, json={"iteration": 0}),
        HttpCase("accept-iteration-word", "POST", "/sessions/s1/accept", 422, json={"iteration": "one"}),
        HttpCase("accept-iteration-negative", "POST", "/sessions/s1/accept", 422, json={"iteration": -1}),
        HttpCase("accept-iteration-huge", "POST", "/sessions/s1/accept", 422, json={"iteration": 2**70}),
        HttpCase("accept-extra-field", "POST", "/sessions/s1/accept", 422, json={"iteration": 1, "zzz": 1}),
        HttpCase("preview-unknown", "GET", "/sessions/nope/accept-preview", 404, role="viewer"),
        HttpCase("proposal-unknown", "POST", "/sessions/s1/proposals/1", 404, json={"decision": "reject"}),
        HttpCase("proposal-id-zero", "POST", "/sessions/s1/proposals/0", 422, json={"decision": "reject"}),
        HttpCase("proposal-id-huge", "POST", f"/sessions/s1/proposals/{10**23}", 422, json={"decision": "reject"}),
        HttpCase("proposal-bad-decision", "POST", "/sessions/s1/proposals/1", 422, json={"decision": "maybe"}),
        HttpCase(
            "pois-duplicate-names",
            "PUT",
            "/maps/{H}/points-of-interest",
            422,
            json={"points_of_interest": [{"name": "a", "x": 1, "y": 1}, {"name": "a", "x": 2, "y": 2}]},
        ),
        HttpCase(
            "pois-off-the-map",
            "PUT",
            "/maps/{H}/points-of-interest",
            422,
            json={"points_of_interest": [{"name": "a", "x": 900, "y": 1}]},
        ),
        HttpCase(
            "pois-far-away",
            "PUT",
            "/maps/{H}/points-of-interest",
            422,
            json={"points_of_interest": [{"name": "a", "x": 1e308, "y": 1}]},
        ),
        HttpCase(
            "pois-no-name",
            "PUT",
            "/maps/{H}/points-of-interest",
            422,
            json={"points_of_interest": [{"name": "", "x": 1, "y": 1}]},
        ),
        HttpCase(
            "pois-unknown-map",
            "PUT",
            "/maps/" + "f" * 64 + "/points-of-interest",
            404,
            json={"points_of_interest": [{"name": "a", "x": 1, "y": 1}]},
        ),
        HttpCase(
            "pois-bad-hash",
            "PUT",
            "/maps/xyz/points-of-interest",
            422,
            json={"points_of_interest": [{"name": "a", "x": 1, "y": 1}]},
        ),
        HttpCase(
            "pois-by-operator",
            "PUT",
            "/maps/{H}/points-of-interest",
            403,
            role="operator",
            json={"points_of_interest": [{"name": "a", "x": 1, "y": 1}]},
        ),
        HttpCase("accept-by-operator", "POST", "/sessions/s1/accept", 403, role="operator"),
        HttpCase("accept-closed", "POST", "/sessions/s3/accept", 409),
        HttpCase(
            "answer-closed", "POST", "/sessions/s3/answers", 409, json={"iteration": 1, "choice": "a"}, role="operator"
        ),
        HttpCase("modify-closed", "POST", "/sessions/s3/modifications", 409, json={"spec_version": 2}),
        HttpCase("close-unknown", "POST", "/sessions/nope/close", 404, json={"reason": "r"}),
        HttpCase("close-bad-id", "POST", "/sessions/a%20b/close", 422, json={}),
        HttpCase("close-by-viewer", "POST", "/sessions/s1/close", 403, json={}, role="viewer"),
        HttpCase("close-robots-by-operator", "POST", "/sessions/s2/close", 403, json={}, role="operator"),
        HttpCase("close-reason-number", "POST", "/sessions/s1/close", 422, json={"reason": 5}),
        HttpCase("close-reason-too-long", "POST", "/sessions/s1/close", 422, json={"reason": "r" * 501}),
        HttpCase("close-reason-huge", "POST", "/sessions/s1/close", 413, json={"reason": BIG}),
        HttpCase("close-reason-surrogate", "POST", "/sessions/s1/close", 422, content=_dump({"reason": SURROGATE})),
        HttpCase("close-extra-field", "POST", "/sessions/s1/close", 422, json={"reason": "r", "zzz": 1}),
        HttpCase("close-body-list", "POST", "/sessions/s1/close", 422, json=[]),
        assign("unknown-poi", 422, [{**one, "task": {"from": "nowhere", "to": "{P1}"}}]),
        assign("unknown-spec", 404, [{**one, "spec_id": "nope"}]),
        assign("robot-id", 422, [{**one, "robot_id": "a b"}]),
        assign("duplicate-robot", 422, [one, one]),
        assign("start-in-a-wall", 422, [wall]),
        assign("too-many", 413, [{**one, "robot_id": f"r{i}"} for i in range(21)]),
        assign("empty-task", 422, [{**one, "task": {}}]),
        assign("robot-a-session-holds-elsewhere", 409, [one, {"robot_id": "robot-2", "spec_id": "wh", "task": TASK}]),
        HttpCase("assign-by-operator", "PUT", "/fleet/assignments", 403, json={"assignments": [one]}, role="operator"),
        HttpCase("version-stale", "POST", "/specs/wh/versions", 409, json={"base_version": 1, "geojson": GEO}),
        HttpCase("version-unknown-spec", "POST", "/specs/nope/versions", 404, json={"base_version": 1, "geojson": GEO}),
        HttpCase("create-existing", "POST", "/specs", 409, json={"spec_id": "wh", "map_hash": "{H}", "geojson": GEO}),
        HttpCase(
            "create-unknown-map", "POST", "/specs", 404, json={"spec_id": "n", "map_hash": "f" * 64, "geojson": GEO}
        ),
        HttpCase(
            "create-bad-map-hash", "POST", "/specs", 422, json={"spec_id": "n", "map_hash": "xyz", "geojson": GEO}
        ),
        HttpCase("create-bad-id", "POST", "/specs", 422, json={"spec_id": "a b", "map_hash": "{H}", "geojson": GEO}),
        HttpCase("revert-unknown-version", "POST", "/specs/wh/revert", 404, json={"to_version": 7}),
        HttpCase("plan-weights-count", "POST", "/plan", 422, json={"spec_id": "wh", "tasks": [TASK], "weights": [1.0]}),
        HttpCase("plan-too-many-tasks", "POST", "/plan", 413, json={"spec_id": "wh", "tasks": [TASK] * 11}),
        HttpCase("generate-too-narrow", "POST", "/maps/generate", 422, json={"width_m": 29}),
        HttpCase("generate-too-wide", "POST", "/maps/generate", 422, json={"width_m": 1e308}),
        HttpCase("generate-seed-over", "POST", "/maps/generate", 422, json={"seed": 2**40}),
        HttpCase("get-spec-bad-id", "GET", "/specs/a%20b", 422, role="viewer"),
        HttpCase("get-spec-long-id", "GET", "/specs/" + "i" * 100, 422, role="viewer"),
        HttpCase("get-spec-surrogate", "GET", "/specs/%ED%A0%80", 422, role="viewer"),
        HttpCase("get-version-word", "GET", "/specs/wh/versions/one", 422, role="viewer"),
        HttpCase("get-version-huge", "GET", "/specs/wh/versions/" + "9" * 30, 422, role="viewer"),
        HttpCase("get-version-zero", "GET", "/specs/wh/versions/0", 422, role="viewer"),
        HttpCase("get-map-bad-hash", "GET", "/maps/xyz", 422, role="viewer"),
        HttpCase("get-map-unknown", "GET", "/maps/" + "f" * 64, 404, role="viewer"),
        HttpCase("diff-missing-b", "GET", "/specs/wh/diff?a=1", 422, role="viewer"),
        HttpCase("diff-huge", "GET", f"/specs/wh/diff?a=1&b={2**70}", 422, role="viewer"),
        HttpCase("session-bad-id", "GET", "/sessions/a%20b", 422, role="viewer"),
        HttpCase("report-unknown", "GET", "/sessions/nope/report", 404, role="viewer"),
        HttpCase("unknown-path", "GET", "/nowhere", 404, role="viewer"),
        HttpCase("wrong-method", "DELETE", "/specs", 405, role="viewer"),
        HttpCase("no-token", "POST", "/specs", 401, content=b"{nope", role=""),
        HttpCase("bad-token", "POST", "/specs", 401, content=b"{nope", role="", headers={"Authorization": "Bearer x"}),
        HttpCase("basic-auth", "GET", "/specs", 401, role="", headers={"Authorization": "Basic eDp5"}),
        HttpCase("viewer-writes", "POST", "/specs", 403, content=b"{nope", role="viewer"),
    ]


def bus_cases() -> list[BusCase]:
    deep: Any = 1
    for _ in range(600):
        deep = [deep]
    garbage: list[tuple[str, bytes]] = [
        ("empty", b""),
        ("not-msgpack", b"\xc1\xc1\xc1"),
        ("a-list", msgpack.packb([1, 2])),
        ("no-version", msgpack.packb({"spec_id": "wh"})),
        ("wrong-version", msgpack.packb({"v": 2})),
        ("deep", msgpack.packb({"v": 1, "x": deep})),
        ("bad-utf8", b"\x81\xa1v\x01" + b"\x81\xa2k\xff\xa1x"),
        ("unknown-field", pack({"zzz": 1})),
    ]
    writes = [
        ("store", "spec/create"),
        ("store", "fleet/put"),
        ("learner", "session/create"),
        ("learner", "session/close"),
    ]
    reads = [("store", "spec/get"), ("learner", "session/status")]
    out = [
        BusCase(f"bus-{s}-{o.replace('/', '-')}-{label}", s, o, raw)
        for s, o in writes + reads
        for label, raw in garbage
    ]
    out += [
        BusCase(
            "bus-spec-create-deep-geojson",
            "store",
            "spec/create",
            {
                "spec_id": "n",
                "map_hash": "{H}",
                "geojson": {"type": "FeatureCollection", "features": [], "x": deep_dict(20)},
                "author": "a",
                "message": "m",
            },
        ),
        BusCase(
            "bus-spec-create-unknown-map",
            "store",
            "spec/create",
            pack({"spec_id": "n", "map_hash": "f" * 64, "geojson": GEO, "author": "a", "message": "m"}),
            "not_found",
        ),
        BusCase(
            "bus-fleet-bad-robot",
            "store",
            "fleet/put",
            pack({"name": "default", "doc": {"assignments": [{"robot_id": "a b", "spec_id": "wh", "task": {}}]}}),
        ),
        BusCase(
            "bus-answer-huge-iteration",
            "learner",
            "session/answer",
            pack({"session_id": "s1", "iteration": 2**40, "choice": "a"}),
        ),
        BusCase(
            "bus-answer-other-choice",
            "learner",
            "session/answer",
            pack({"session_id": "s1", "iteration": 1, "choice": "b"}),
            "conflict",
        ),
        BusCase(  # the learner checks the closer's role too, not only the gateway
            "bus-close-by-viewer",
            "learner",
            "session/close",
            pack({"session_id": "s1", "author": "v", "role": "viewer"}),
            "forbidden",
        ),
        BusCase(
            "bus-close-robots-by-operator",
            "learner",
            "session/close",
            pack({"session_id": "s2", "author": "o", "role": "operator"}),
            "forbidden",
        ),
        BusCase(
            "bus-close-unknown-role",
            "learner",
            "session/close",
            pack({"session_id": "s1", "author": "x", "role": "root"}),
            "forbidden",
        ),
        BusCase(
            "bus-answer-closed",
            "learner",
            "session/answer",
            pack({"session_id": "s3", "iteration": 1, "choice": "a"}),
            "conflict",
        ),
        BusCase(
            "bus-assign-duplicate", "learner", "robots/assign", pack({"doc": {"assignments": [ASSIGNED, ASSIGNED]}})
        ),
        BusCase(
            "bus-assign-unknown-spec",
            "learner",
            "robots/assign",
            pack({"doc": {"assignments": [{**ASSIGNED, "spec_id": "nope"}]}}),
            "not_found",
        ),
        BusCase(
            "bus-map-bad-cells",
            "store",
            "map/put",
            pack(
                {
                    "map": {
                        "name": "m",
                        "cells": {"nd": "|i1", "shape": [2, 2], "data": b"\0"},
                        "resolution": 1.0,
                        "origin": [0.0, 0.0],
                    }
                }
            ),
        ),
        BusCase(
            "bus-map-too-many-cells",
            "store",
            "map/put",
            pack(
                {
                    "map": {
                        "name": "m",
                        "cells": {"nd": "|i1", "shape": [1100, 1000], "data": bytes(1_100_000)},
                        "resolution": 1.0,
                        "origin": [0.0, 0.0],
                    }
                }
            ),
            "too_large",
        ),
        BusCase(
            "bus-log-append-conflict",
            "store",
            "log/append",
            pack({"session_id": "s1", "idem_key": "created", "kind": "created", "body": b"other"}),
            "conflict",
        ),
    ]
    return out


def deep_dict(n: int) -> Any:
    d: Any = 1
    for _ in range(n):
        d = {"k": d}
    return d


ASSIGNED = {
    "robot_id": "robot-1",
    "spec_id": "wh",
    "task": {"task_id": "t", "start": {"x": 1.0, "y": 1.0}, "goal": {"x": 2.0, "y": 2.0}},
}
