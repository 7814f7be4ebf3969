"""HTTP cases of uploaded files: Nav2 map YAML and PGM/PNG images, MovingAI maps, Nav2 imports."""

from __future__ import annotations

import json
import struct
import zlib
from typing import Any

from tests.integration.bad_cases.common import HttpCase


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


MOVINGAI = b"type octile\nheight 1\nwidth 1\nmap\n.\n"
LONG_NAME = "m" * 300  # over the 255 bytes a file system holds in one name


def _drive(rows: int) -> bytes:
    """A recorded drive of ``rows`` poses along x at 1 m/s, 10 Hz (every check of a recording passes)."""
    return ("t,x,y,heading,speed\n" + "".join(f"{i / 10:g},{1 + i / 10:g},1,0,1\n" for i in range(rows))).encode()


def _multipart(field: str, filename: bytes, body: bytes) -> bytes:
    """A multipart body of one file whose name is sent as these very bytes (a client would escape a NUL)."""
    disposition = b'Content-Disposition: form-data; name="' + field.encode() + b'"; filename="' + filename + b'"'
    return b"--XX\r\n" + disposition + b"\r\nContent-Type: text/plain\r\n\r\n" + body + b"\r\n--XX--\r\n"


def file_cases() -> list[HttpCase]:
    def up(label: str, status: int, *files: tuple[str, bytes], data: dict[str, str] | None = None) -> HttpCase:
        return HttpCase(f"map-{label}", "POST", "/maps", status, files=[("files", f) for f in files], data=data)

    return [
        up("no-files", 422),
        up("text-file", 422, ("notes.txt", b"hello")),
        up("two-yamls", 422, ("a.yaml", _yaml()), ("b.yaml", _yaml()), ("m.pgm", PGM)),
        up("image-not-uploaded", 422, ("m.yaml", _yaml())),
        up("image-etc-shadow", 422, ("m.yaml", _yaml("/etc/shadow")), ("m.pgm", PGM)),
        up("image-parent-folder", 422, ("m.yaml", _yaml("../other.pgm")), ("m.pgm", PGM)),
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
        up("file-name-too-long", 422, (LONG_NAME + ".map", MOVINGAI)),
        up("file-name-too-long-utf8", 422, ("é" * 130 + ".map", MOVINGAI)),  # 260 bytes
        HttpCase(
            "map-file-name-nul",
            "POST",
            "/maps",
            422,
            content=_multipart("files", b"m\x00.map", MOVINGAI),
            headers={"content-type": "multipart/form-data; boundary=XX"},
        ),
        HttpCase(
            "demonstrations-file-name-too-long",
            "POST",
            "/robot-types/tugger/style/demonstrations",
            422,
            files=[("demonstrations", (LONG_NAME + ".csv", b"t,x,y,heading,speed\n0,1,1,0,0\n1,2,1,0,1\n"))],
            data={"map_hash": "0" * 64},  # the files are taken before the map is looked up
        ),
        HttpCase(  # more rows than one bus request to a planner worker carries (drive_rows=100 here)
            "demonstrations-too-many-rows",
            "POST",
            "/robot-types/tugger/style/demonstrations",
            413,
            files=[("demonstrations", ("a.csv", _drive(60))), ("demonstrations", ("b.csv", _drive(60)))],
            data={"map_hash": "0" * 64},
        ),
        HttpCase(
            "nav2-file-name-too-long",
            "POST",
            "/imports/nav2",
            422,
            files=[("map", (LONG_NAME + ".yaml", _yaml())), ("map", ("m.pgm", PGM))],
            data={"spec_id": "nav"},
        ),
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
