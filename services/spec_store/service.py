"""spec_store on the bus: each operation decodes, calls the repository, encodes.

Specifications are validated against their map before anything is written; every new
version is announced on ``prefleet/@v1/<site>/spec/<spec_id>/<version>``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import zenoh
from prometheus_client import CollectorRegistry, Counter

from services.bus.rpc import Handler
from services.spec_store.repository import SpecRepository, SpecVersion
from shared import keys
from shared.errors import InvalidInput
from shared.rules.diff import diff_specs
from shared.rules.geojson import spec_from_geojson
from shared.wire import decode, encode, grid_from_wire, grid_to_wire, read_int, read_list, read_map, read_str, read_text


def version_to_wire(v: SpecVersion) -> dict[str, Any]:
    d = dataclasses.asdict(v)
    d["weights"] = list(v.weights) if v.weights is not None else None
    return d


class SpecStoreService:
    """The request handlers of spec_store for one site."""

    def __init__(
        self, repo: SpecRepository, session: zenoh.Session, site: str, registry: CollectorRegistry | None = None
    ) -> None:
        self.repo = repo
        self.session = session
        self.site = site
        self._written = (
            Counter("prefleet_spec_versions_written", "Specification versions written", registry=registry)
            if registry
            else None
        )

    def handlers(self) -> dict[str, Handler]:
        ops = {
            "map/put": self.map_put,
            "map/get": self.map_get,
            "spec/create": self.spec_create,
            "spec/update": self.spec_update,
            "spec/get": self.spec_get,
            "spec/list": self.spec_list,
            "spec/diff": self.spec_diff,
            "spec/revert": self.spec_revert,
            "log/append": self.log_append,
            "log/read": self.log_read,
            "log/sessions": self.log_sessions,
            "fleet/put": self.fleet_put,
            "fleet/get": self.fleet_get,
        }
        return {keys.store(self.site, op): fn for op, fn in ops.items()}

    def _announce(self, v: SpecVersion) -> None:
        body = {"spec_id": v.spec_id, "version": v.version, "map_hash": v.map_hash, "author": v.author}
        self.session.put(keys.spec_version(self.site, v.spec_id, v.version), encode(body))
        if self._written is not None:
            self._written.inc()

    def _validated(self, map_hash: str, geojson: dict[str, Any]) -> None:
        grid = self.repo.get_map(map_hash)
        spec_from_geojson(geojson, bounds=grid.bounds)

    def map_put(self, payload: bytes | None) -> bytes:
        grid = grid_from_wire(read_map(decode(payload), "map"))
        h, created = self.repo.put_map(grid)
        return encode({"map_hash": h, "created": created})

    def map_get(self, payload: bytes | None) -> bytes:
        doc = decode(payload)
        return encode({"map": grid_to_wire(self.repo.get_map(read_text(doc, "map_hash", max_len=64)))})

    def spec_create(self, payload: bytes | None) -> bytes:
        doc = decode(payload)
        spec_id = keys.check_id("spec_id", read_text(doc, "spec_id", max_len=64))
        map_hash, geojson = read_text(doc, "map_hash", max_len=64), read_map(doc, "geojson")
        self._validated(map_hash, geojson)
        v = self.repo.create_spec(
            spec_id,
            map_hash=map_hash,
            geojson=geojson,
            author=read_text(doc, "author", max_len=200),
            message=read_text(doc, "message", max_len=2000),
        )
        self._announce(v)
        return encode({"version": version_to_wire(v)})

    def spec_update(self, payload: bytes | None) -> bytes:
        doc = decode(payload)
        spec_id = read_text(doc, "spec_id", max_len=64)
        base = read_int(doc, "base_version", lo=1)
        assert base is not None
        geojson = read_map(doc, "geojson")
        current = self.repo.get_spec(spec_id)
        self._validated(current.map_hash, geojson)
        weights = None
        if doc.get("weights") is not None:
            raw = read_list(doc, "weights", max_len=100_000)
            if not all(isinstance(x, int | float) and not isinstance(x, bool) for x in raw):
                raise InvalidInput("weights", "a list of numbers")
            weights = tuple(float(x) for x in raw)
        v = self.repo.add_version(
            spec_id,
            base_version=base,
            geojson=geojson,
            author=read_text(doc, "author", max_len=200),
            message=read_text(doc, "message", max_len=2000),
            weights=weights,
        )
        self._announce(v)
        return encode({"version": version_to_wire(v)})

    def spec_get(self, payload: bytes | None) -> bytes:
        doc = decode(payload)
        v = self.repo.get_spec(read_text(doc, "spec_id", max_len=64), read_int(doc, "version", lo=1, optional=True))
        return encode({"version": version_to_wire(v)})

    def spec_list(self, payload: bytes | None) -> bytes:
        doc = decode(payload)
        spec_id = read_str(doc, "spec_id", max_len=64, optional=True)
        items = self.repo.list_versions(spec_id) if spec_id else self.repo.list_specs()
        return encode({"versions": [version_to_wire(v) for v in items]})

    def spec_diff(self, payload: bytes | None) -> bytes:
        doc = decode(payload)
        spec_id = read_text(doc, "spec_id", max_len=64)
        a, b = read_int(doc, "a", lo=1), read_int(doc, "b", lo=1)
        va, vb = self.repo.get_spec(spec_id, a), self.repo.get_spec(spec_id, b)
        d = diff_specs(spec_from_geojson(va.geojson), spec_from_geojson(vb.geojson))
        return encode({"added": list(d.added), "removed": list(d.removed), "changed": list(d.changed)})

    def spec_revert(self, payload: bytes | None) -> bytes:
        doc = decode(payload)
        spec_id = read_text(doc, "spec_id", max_len=64)
        target = self.repo.get_spec(spec_id, read_int(doc, "to_version", lo=1))
        latest = self.repo.get_spec(spec_id)
        message = read_str(doc, "message", max_len=2000, optional=True) or f"revert to version {target.version}"
        v = self.repo.add_version(
            spec_id,
            base_version=latest.version,
            geojson=target.geojson,
            author=read_text(doc, "author", max_len=200),
            message=message,
            weights=target.weights,
        )
        self._announce(v)
        return encode({"version": version_to_wire(v)})

    def log_append(self, payload: bytes | None) -> bytes:
        doc = decode(payload)
        body = doc.get("body")
        if not isinstance(body, bytes):
            raise InvalidInput("body", "the event as bytes")
        seq, created = self.repo.append_event(
            keys.check_id("session_id", read_text(doc, "session_id", max_len=64)),
            read_text(doc, "idem_key", max_len=200),
            read_text(doc, "kind", max_len=64),
            body,
        )
        return encode({"seq": seq, "created": created})

    def log_read(self, payload: bytes | None) -> bytes:
        doc = decode(payload)
        events = self.repo.read_events(
            read_text(doc, "session_id", max_len=64), read_int(doc, "from_seq", lo=1, optional=True) or 1
        )
        return encode(
            {
                "events": [
                    {"seq": e.seq, "kind": e.kind, "body": e.body, "idem_key": e.idem_key, "created_at": e.created_at}
                    for e in events
                ]
            }
        )

    def log_sessions(self, payload: bytes | None) -> bytes:
        decode(payload)
        return encode(
            {"sessions": [{"session_id": s, "last_kind": k, "events": n} for s, k, n in self.repo.sessions()]}
        )

    def fleet_put(self, payload: bytes | None) -> bytes:
        doc = decode(payload)
        self.repo.put_fleet(read_text(doc, "name", max_len=64), read_map(doc, "doc"))
        return encode({"ok": True})

    def fleet_get(self, payload: bytes | None) -> bytes:
        doc = decode(payload)
        return encode({"doc": self.repo.get_fleet(read_text(doc, "name", max_len=64))})
