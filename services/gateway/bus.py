"""The gateway's side of the bus: one session, the worker pool, and a features cache."""

from __future__ import annotations

import logging
from typing import Any

import zenoh

from services.bus.config import BusConfig
from services.bus.rpc import request
from services.gateway.events import EventHub
from services.planner.dispatcher import PoolPlanner, WorkerPool
from services.planner.worker import PlannerCache, store_fetch
from shared import keys
from shared.lattice import LatticeConfig
from shared.rules.features import FeatureMatrix
from shared.wire import decode

log = logging.getLogger(__name__)


def _payload(reply: dict[str, Any]) -> dict[str, Any]:
    """A bus reply without its wire schema version (HTTP has its own, the API version)."""
    return {k: v for k, v in reply.items() if k != "v"}


class GatewayBus:
    def __init__(self, cfg: BusConfig) -> None:
        self.cfg = cfg
        self.session = zenoh.open(cfg.zenoh_config())
        self.pool = WorkerPool(self.session, cfg.site, timeout_s=60.0)
        self._cache = PlannerCache(
            store_fetch(self.session, cfg.site, cfg.timeout_s), max_bytes=256 * 2**20, lattice=LatticeConfig()
        )
        self.hub = EventHub()
        self._subs = [
            self.session.declare_subscriber(keys.learner_events_all(cfg.site), self._on_learner_event),
            self.session.declare_subscriber(keys.spec_versions_all(cfg.site), self._on_spec_version),
        ]

    def _on_learner_event(self, sample: zenoh.Sample) -> None:
        try:
            doc = decode(sample.payload.to_bytes())
            self.hub.publish(str(doc.pop("kind")), doc)
        except Exception as exc:  # a garbled notice is dropped, never fatal
            log.warning("ignored an event on %s: %s", sample.key_expr, exc)

    def _on_spec_version(self, sample: zenoh.Sample) -> None:
        try:
            doc = decode(sample.payload.to_bytes())
            self.hub.publish("spec", {"spec_id": str(doc["spec_id"]), "version": int(doc["version"])})
        except Exception as exc:
            log.warning("ignored a spec announcement on %s: %s", sample.key_expr, exc)

    def close(self) -> None:
        for sub in reversed(self._subs):
            sub.undeclare()  # type: ignore[no-untyped-call]
        self.pool.close()
        self.session.close()  # type: ignore[no-untyped-call]

    def store(self, op: str, body: dict[str, Any], timeout: float | None = None) -> dict[str, Any]:
        reply = request(self.session, keys.store(self.cfg.site, op), body, timeout=timeout or self.cfg.timeout_s)
        return _payload(reply)

    def learner(self, op: str, body: dict[str, Any], timeout: float = 120.0) -> dict[str, Any]:
        return _payload(request(self.session, keys.learner(self.cfg.site, op), body, timeout=timeout))

    def features(self, map_hash: str, spec_id: str, version: int) -> FeatureMatrix:
        return self._cache.get(map_hash, spec_id, version).features

    def planner(self, map_hash: str, spec_id: str, version: int, dim: int) -> PoolPlanner:
        return self.pool.planner(map_hash=map_hash, spec_id=spec_id, spec_version=version, dim=dim)

    def ready(self) -> dict[str, bool]:
        """Which services answer right now (liveliness tokens)."""

        def alive(service: str) -> bool:
            key = keys.alive_all(self.cfg.site, service)
            return any(r.ok is not None for r in self.session.liveliness().get(key, timeout=1.0))

        return {s: alive(s) for s in ("spec_store", "planner", "learner")}
