"""A fleet on loopback for the benchmarks: router in this process, spec_store and planner workers."""

from __future__ import annotations

import socket
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from services.bus.config import client_config, router_config
from services.bus.rpc import BusClient
from services.launcher import Proc, spawn, stop, wait_alive
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.common import GridMsg
from shared.rules.geojson import spec_to_geojson
from shared.sites.site import Site

SITE = "bench"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class LocalFleet:
    session: zenoh.Session
    map_hash: str
    bus: list[str]
    logs: Path
    procs: list[Proc] = field(default_factory=list)

    def add_worker(self, worker_id: str) -> None:
        self.procs.append(spawn(f"planner-{worker_id}", ["planner", "--id", worker_id, *self.bus], log_dir=self.logs))
        wait_alive(self.session, SITE, "planner", worker_id, proc=self.procs[-1])


@contextmanager
def local_fleet(site: Site, spec_id: str = "wh") -> Iterator[LocalFleet]:
    """Router, spec_store with the site's map and spec (version 1); add workers with ``add_worker``."""
    port = free_port()
    with (
        tempfile.TemporaryDirectory() as tmp,
        zenoh.open(router_config(port, SITE).zenoh_config()),
        zenoh.open(client_config(port, SITE, timeout_s=60).zenoh_config()) as session,
    ):
        bus = ["--site", SITE, "--connect", f"tcp/127.0.0.1:{port}", "--log-level", "WARNING"]
        procs = [spawn("spec_store", ["spec-store", "--data-dir", tmp, *bus], log_dir=Path(tmp))]
        try:
            wait_alive(session, SITE, "spec_store", "main", proc=procs[0])
            call = BusClient(session, SITE, 60, user="local")
            h = call(ops.MAP_PUT, st.MapPut(map=GridMsg.of(site.grid))).map_hash
            spec = st.SpecCreate(
                spec_id=spec_id, map_hash=h, author="bench", message="bench", geojson=spec_to_geojson(site.spec)
            )
            call(ops.SPEC_CREATE, spec)
            fleet = LocalFleet(session, h, bus, Path(tmp), procs)
            yield fleet
        finally:
            stop(procs)
