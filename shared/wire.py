"""Wire messages: msgpack payloads with a schema version, validated on decoding.

Every payload is a msgpack map ``{"v": 1, ...}``. Numpy arrays travel as
``{"nd": dtype, "shape": [...], "data": bytes}`` (little-endian, dtypes from an allowlist).
Decoding refuses other schema versions, wrong types, oversize payloads and arrays whose
bytes do not match their shape, with an :class:`~shared.errors.InvalidInput` naming the field.
Error replies are ``{"v": 1, "error": {"code": ..., "message": ..., "field": ...}}``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import msgpack
import numpy as np
import numpy.typing as npt

from shared.errors import AlreadyExists, InvalidInput, NotFound, PlanningError, PrefleetError
from shared.maps.grid import OccupancyGrid, PointOfInterest
from shared.planning.task import PlanResult, Pose, Task

SCHEMA_VERSION = 1
MAX_PAYLOAD_BYTES = 64 * 2**20
MAX_LIST = 100_000
_DTYPES = {"<f8": np.float64, "<i8": np.int64, "<i4": np.int32, "|i1": np.int8, "|u1": np.uint8}


class RemoteError(PrefleetError):
    """An error reply from another service, with the code it gave."""

    def __init__(self, code: str, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.code = code
        self.field = field


def _pack_default(obj: object) -> object:
    if isinstance(obj, np.ndarray):
        arr = np.ascontiguousarray(obj)
        if arr.dtype.newbyteorder("<").str not in _DTYPES:
            raise InvalidInput("array", "float64, int64, int32, int8 or uint8 data", str(arr.dtype))
        arr = arr.astype(arr.dtype.newbyteorder("<"), copy=False)
        return {"nd": arr.dtype.str, "shape": list(arr.shape), "data": arr.tobytes()}
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    raise TypeError(f"cannot encode {type(obj).__name__}")


def encode(body: Mapping[str, Any]) -> bytes:
    """A versioned msgpack payload."""
    return msgpack.packb({"v": SCHEMA_VERSION, **body}, default=_pack_default, use_bin_type=True)


def decode(data: bytes | None) -> dict[str, Any]:
    """Unpack and check the envelope; raises :class:`RemoteError` for error replies."""
    if data is None or len(data) == 0:
        raise InvalidInput("payload", "a msgpack map with a schema version")
    if len(data) > MAX_PAYLOAD_BYTES:
        raise InvalidInput("payload", f"at most {MAX_PAYLOAD_BYTES} bytes", len(data))
    try:
        doc = msgpack.unpackb(data, raw=False, strict_map_key=True, max_bin_len=MAX_PAYLOAD_BYTES)
    except (
        ValueError,
        msgpack.exceptions.ExtraData,
        msgpack.exceptions.FormatError,
        msgpack.exceptions.StackError,
        TypeError,
    ) as exc:
        raise InvalidInput("payload", "valid msgpack", type(exc).__name__) from exc
    if not isinstance(doc, dict):
        raise InvalidInput("payload", "a msgpack map")
    if doc.get("v") != SCHEMA_VERSION:
        raise InvalidInput("v", f"schema version {SCHEMA_VERSION}", doc.get("v"))
    err = doc.get("error")
    if err is not None:
        e = err if isinstance(err, dict) else {}
        raise RemoteError(str(e.get("code", "error")), str(e.get("message", "remote error")), e.get("field"))
    return doc


def error_body(exc: BaseException) -> dict[str, Any]:
    """The error reply for an exception (unknown exceptions become ``internal``)."""
    if isinstance(exc, PrefleetError):
        field = getattr(exc, "field", None)
        return {"error": {"code": exc.code, "message": exc.message, "field": field}}
    return {"error": {"code": "internal", "message": f"{type(exc).__name__}: {exc}", "field": None}}


def raise_for(code: str, message: str, field: str | None) -> None:
    """Re-raise a remote error as the matching local error type where one exists."""
    if code in ("invalid_input", "format_error"):
        raise InvalidInput(field or "request", message)
    if code == "not_found":
        raise NotFound("resource", message)
    if code == "already_exists":
        raise AlreadyExists("resource", message)
    if code == "planning_error":
        raise PlanningError(message)
    raise RemoteError(code, message, field)


# -- field readers -------------------------------------------------------------------------
def req(doc: Mapping[str, Any], name: str, where: str = "") -> Any:
    if name not in doc:
        raise InvalidInput(f"{where}{name}", "a value (required field)")
    return doc[name]


def read_str(
    doc: Mapping[str, Any], name: str, *, where: str = "", max_len: int = 10_000, optional: bool = False
) -> str | None:
    if optional and doc.get(name) is None:
        return None
    v = req(doc, name, where)
    if not isinstance(v, str) or len(v) > max_len:
        raise InvalidInput(f"{where}{name}", f"a string of at most {max_len} characters", type(v).__name__)
    return v


def read_text(doc: Mapping[str, Any], name: str, *, where: str = "", max_len: int = 10_000) -> str:
    v = read_str(doc, name, where=where, max_len=max_len)
    assert v is not None
    return v


def read_int(
    doc: Mapping[str, Any], name: str, *, where: str = "", lo: int = -(2**62), hi: int = 2**62, optional: bool = False
) -> int | None:
    if optional and doc.get(name) is None:
        return None
    v = req(doc, name, where)
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise InvalidInput(f"{where}{name}", f"an integer in {lo}..{hi}", v)
    return v


def read_float(doc: Mapping[str, Any], name: str, *, where: str = "", optional: bool = False) -> float | None:
    if optional and doc.get(name) is None:
        return None
    v = req(doc, name, where)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InvalidInput(f"{where}{name}", "a finite number", v)
    return float(v)


def read_list(doc: Mapping[str, Any], name: str, *, where: str = "", max_len: int = MAX_LIST) -> list[Any]:
    v = req(doc, name, where)
    if not isinstance(v, list) or len(v) > max_len:
        raise InvalidInput(f"{where}{name}", f"a list of at most {max_len} items", type(v).__name__)
    return v


def read_map(doc: Mapping[str, Any], name: str, *, where: str = "") -> dict[str, Any]:
    v = req(doc, name, where)
    if not isinstance(v, dict):
        raise InvalidInput(f"{where}{name}", "a map", type(v).__name__)
    return v


def read_array(
    doc: Mapping[str, Any],
    name: str,
    *,
    where: str = "",
    dtype: type = np.float64,
    ndim: int | None = None,
    max_size: int = 50_000_000,
) -> npt.NDArray[Any]:
    field = f"{where}{name}"
    v = req(doc, name, where)
    if not isinstance(v, dict) or not {"nd", "shape", "data"} <= set(v):
        raise InvalidInput(field, "an array {nd, shape, data}")
    want = np.dtype(dtype).newbyteorder("<").str if np.dtype(dtype).itemsize > 1 else np.dtype(dtype).str
    if v["nd"] != want:
        raise InvalidInput(f"{field}.nd", f"dtype {want}", v["nd"])
    shape = v["shape"]
    if not isinstance(shape, list) or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in shape):
        raise InvalidInput(f"{field}.shape", "a list of non-negative integers", shape)
    if ndim is not None and len(shape) != ndim:
        raise InvalidInput(f"{field}.shape", f"{ndim} dimensions", len(shape))
    size = int(np.prod(shape)) if shape else 1
    if size > max_size:
        raise InvalidInput(f"{field}.shape", f"at most {max_size} elements", size)
    data = v["data"]
    if not isinstance(data, bytes) or len(data) != size * np.dtype(want).itemsize:
        raise InvalidInput(f"{field}.data", f"{size * np.dtype(want).itemsize} bytes for shape {shape}")
    arr: npt.NDArray[Any] = np.frombuffer(data, dtype=want).reshape(shape).astype(dtype)
    if arr.dtype.kind == "f" and not np.isfinite(arr[~np.isposinf(arr)]).all():
        raise InvalidInput(field, "finite numbers (or +inf)")
    return arr


# -- tasks and plans -----------------------------------------------------------------------
def pose_to_wire(p: Pose) -> dict[str, Any]:
    return {"x": p.x, "y": p.y, "heading": p.heading, "speed": p.speed}


def pose_from_wire(doc: object, where: str) -> Pose:
    if not isinstance(doc, dict):
        raise InvalidInput(where.rstrip("."), "a pose {x, y, heading, speed}")
    x, y = read_float(doc, "x", where=where), read_float(doc, "y", where=where)
    assert x is not None and y is not None
    return Pose(
        x,
        y,
        read_int(doc, "heading", where=where, lo=0, hi=7, optional=True),
        read_int(doc, "speed", where=where, lo=0, hi=64, optional=True),
    )


def task_to_wire(t: Task) -> dict[str, Any]:
    return {"task_id": t.task_id, "start": pose_to_wire(t.start), "goal": pose_to_wire(t.goal)}


def task_from_wire(doc: object, where: str) -> Task:
    if not isinstance(doc, dict):
        raise InvalidInput(where.rstrip("."), "a task {task_id, start, goal}")
    tid = read_text(doc, "task_id", where=where, max_len=200)
    return Task(
        tid, pose_from_wire(doc.get("start"), f"{where}start."), pose_from_wire(doc.get("goal"), f"{where}goal.")
    )


def result_to_wire(r: PlanResult) -> dict[str, Any]:
    return {
        "task_id": r.task_id,
        "states": r.states,
        "edges": r.edges,
        "primitives": r.primitives,
        "arrival": r.arrival,
        "travel_time": r.travel_time,
        "phi": r.phi,
        "cost": r.cost,
        "poses": r.poses,
    }


def result_from_wire(doc: object, where: str) -> PlanResult:
    if not isinstance(doc, dict):
        raise InvalidInput(where.rstrip("."), "a plan result")
    states = read_array(doc, "states", where=where, dtype=np.int64, ndim=1)
    edges = read_array(doc, "edges", where=where, dtype=np.int64, ndim=1)
    if edges.size != max(states.size - 1, 0):
        raise InvalidInput(f"{where}edges", "one edge fewer than states")
    travel, cost = read_float(doc, "travel_time", where=where), read_float(doc, "cost", where=where)
    assert travel is not None and cost is not None
    return PlanResult(
        task_id=read_text(doc, "task_id", where=where, max_len=200),
        states=states,
        edges=edges,
        primitives=read_array(doc, "primitives", where=where, dtype=np.int64, ndim=1),
        arrival=read_array(doc, "arrival", where=where, dtype=np.float64, ndim=1),
        travel_time=travel,
        phi=read_array(doc, "phi", where=where, dtype=np.float64, ndim=1),
        cost=cost,
        poses=read_array(doc, "poses", where=where, dtype=np.float64, ndim=2) if "poses" in doc else np.zeros((0, 4)),
    )


@dataclass(frozen=True, eq=False)
class PlanRequest:
    """A batch for a planner worker: tasks x weight rows on one (map, spec version)."""

    map_hash: str
    spec_id: str
    spec_version: int
    tasks: tuple[Task, ...]
    weights: npt.NDArray[np.float64]  # (m, d)

    def to_wire(self) -> bytes:
        return encode(
            {
                "map_hash": self.map_hash,
                "spec_id": self.spec_id,
                "spec_version": self.spec_version,
                "tasks": [task_to_wire(t) for t in self.tasks],
                "weights": self.weights,
            }
        )

    @classmethod
    def from_wire(cls, data: bytes | None) -> PlanRequest:
        doc = decode(data)
        tasks = read_list(doc, "tasks", max_len=10_000)
        weights = read_array(doc, "weights", dtype=np.float64, ndim=2, max_size=10_000_000)
        if not tasks or weights.shape[0] == 0:
            raise InvalidInput("tasks", "at least one task and one weight row")
        map_hash = read_text(doc, "map_hash", max_len=64)
        version = read_int(doc, "spec_version", lo=1)
        assert version is not None
        return cls(
            map_hash,
            read_text(doc, "spec_id", max_len=64),
            version,
            tuple(task_from_wire(t, f"tasks[{i}].") for i, t in enumerate(tasks)),
            weights,
        )


def plan_reply(results: Sequence[Sequence[PlanResult]]) -> bytes:
    return encode({"results": [[result_to_wire(r) for r in row] for row in results]})


def plan_reply_from_wire(data: bytes | None) -> list[list[PlanResult]]:
    doc = decode(data)
    rows = read_list(doc, "results")
    out = []
    for k, row in enumerate(rows):
        if not isinstance(row, list):
            raise InvalidInput(f"results[{k}]", "a list of plan results")
        out.append([result_from_wire(r, f"results[{k}][{j}].") for j, r in enumerate(row)])
    return out


@dataclass(frozen=True, eq=False)
class RobotPath:
    """What a robot receives: the path to drive, and why it changed."""

    robot_id: str
    spec_id: str
    spec_version: int
    task_id: str
    times: npt.NDArray[np.float64]  # (n,) seconds from the start
    poses: npt.NDArray[np.float64]  # (n, 4): x m, y m, heading rad, speed m/s
    reason: str

    def to_wire(self) -> bytes:
        return encode(
            {
                "robot_id": self.robot_id,
                "spec_id": self.spec_id,
                "spec_version": self.spec_version,
                "task_id": self.task_id,
                "times": self.times,
                "poses": self.poses,
                "reason": self.reason,
            }
        )

    @classmethod
    def from_wire(cls, data: bytes | None) -> RobotPath:
        doc = decode(data)
        times = read_array(doc, "times", dtype=np.float64, ndim=1)
        poses = read_array(doc, "poses", dtype=np.float64, ndim=2)
        if poses.shape != (times.size, 4):
            raise InvalidInput("poses", f"a {times.size} x 4 array (x, y, heading, speed)", poses.shape)
        version = read_int(doc, "spec_version", lo=1)
        assert version is not None
        return cls(
            read_text(doc, "robot_id", max_len=64),
            read_text(doc, "spec_id", max_len=64),
            version,
            read_text(doc, "task_id", max_len=200),
            times,
            poses,
            read_text(doc, "reason", max_len=500),
        )


# -- maps and spec versions ----------------------------------------------------------------
def grid_to_wire(g: OccupancyGrid) -> dict[str, Any]:
    return {
        "name": g.name,
        "cells": g.cells,
        "resolution": g.resolution,
        "origin": list(g.origin),
        "pois": [[p.name, p.x, p.y, p.kind] for p in g.points_of_interest],
    }


def grid_from_wire(doc: object, where: str = "map.") -> OccupancyGrid:
    if not isinstance(doc, dict):
        raise InvalidInput(where.rstrip("."), "a map {name, cells, resolution, origin, pois}")
    cells = read_array(doc, "cells", where=where, dtype=np.int8, ndim=2, max_size=64_000_000)
    origin = read_list(doc, "origin", where=where, max_len=2)
    if len(origin) != 2 or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in origin):
        raise InvalidInput(f"{where}origin", "[x, y] in metres", origin)
    pois = []
    for i, p in enumerate(read_list(doc, "pois", where=where, max_len=10_000)):
        ok = isinstance(p, list) and len(p) == 4 and isinstance(p[0], str) and isinstance(p[3], str)
        if not ok or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in p[1:3]):
            raise InvalidInput(f"{where}pois[{i}]", "[name, x, y, kind]", p)
        pois.append(PointOfInterest(p[0], float(p[1]), float(p[2]), p[3]))
    res = read_float(doc, "resolution", where=where)
    assert res is not None
    return OccupancyGrid(
        cells.copy(),
        res,
        (float(origin[0]), float(origin[1])),
        tuple(pois),
        read_text(doc, "name", where=where, max_len=200),
    )
