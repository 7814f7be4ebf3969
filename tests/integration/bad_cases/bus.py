"""Bus cases: garbled payloads to every writing and reading operation, and well-formed requests the
services must refuse (unknown ids, wrong roles, stale answers, oversized maps, reused log keys)."""

from __future__ import annotations

from typing import Any

import msgpack

from shared.contracts.base import pack
from tests.integration.bad_cases.common import GEO, BusCase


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
        ("two-documents", pack({"spec_id": "wh"}) + pack({"spec_id": "wh"})),  # bytes after the first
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
            pack({"session_id": "s1", "iteration": 1, "choice": "b", "role": "operator"}),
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
            pack({"session_id": "s3", "iteration": 1, "choice": "a", "role": "operator"}),
            "conflict",
        ),
        # the learner checks the person's role behind the gateway on every change, not only on close
        BusCase(
            "bus-answer-no-role",
            "learner",
            "session/answer",
            pack({"session_id": "s1", "iteration": 1, "choice": "a"}),
            "forbidden",
        ),
        BusCase(
            "bus-answer-by-viewer",
            "learner",
            "session/answer",
            pack({"session_id": "s1", "iteration": 1, "choice": "a", "role": "viewer"}),
            "forbidden",
        ),
        BusCase(
            "bus-correct-by-fleet-manager",
            "learner",
            "session/correct",
            pack({"session_id": "s1", "iteration": 1, "correction": {"via": [[1.0, 1.0]]}, "role": "fleet-manager"}),
            "forbidden",
        ),
        BusCase(
            "bus-accept-by-operator",
            "learner",
            "session/accept",
            pack({"session_id": "s1", "author": "o", "role": "operator"}),
            "forbidden",
        ),
        BusCase(
            "bus-modify-by-viewer",
            "learner",
            "session/modify",
            pack({"session_id": "s1", "spec_version": 1, "role": "viewer"}),
            "forbidden",
        ),
        BusCase(
            "bus-proposal-by-operator",
            "learner",
            "session/proposal",
            pack({"session_id": "s1", "proposal_id": 1, "decision": "reject", "role": "operator"}),
            "forbidden",
        ),
        BusCase(
            "bus-create-by-viewer",
            "learner",
            "session/create",
            pack({"spec_id": "wh", "tasks": [ASSIGNED["task"]], "strategy": "merr", "role": "viewer"}),
            "forbidden",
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
