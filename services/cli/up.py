"""``prefleet up``: the whole fleet on one machine (the embedded default).

Opens a router-mode Zenoh session on 127.0.0.1 (no broker to install), starts spec_store,
planner workers, the learner, the gateway and simulated robots as child processes, loads the
bundled warehouse with its sample specification, assigns the robots to sample tasks, prints
the URLs, and on Ctrl-C or SIGTERM stops every child within 5 s.
"""

from __future__ import annotations

import argparse
import contextlib
import time
from pathlib import Path
from typing import Any

import zenoh

from services.bus.config import client_config, router_config
from services.bus.rpc import BusClient
from services.gateway.config import DEVELOPMENT_TOKENS
from services.launcher import Proc, spawn, stop, wait_alive
from services.runtime import Shutdown, log, setup_logging
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.common import GridMsg, TaskMsg
from shared.errors import AlreadyExists, NotFound
from shared.learning import defaults
from shared.rules.geojson import spec_to_geojson
from shared.sites.warehouse import WarehouseConfig, generate_warehouse

SPEC_ID = "warehouse"


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("up", help=help_text)
    p.add_argument("--site", default="default")
    p.add_argument("--port", type=int, default=7447, help="the router's port on 127.0.0.1")
    p.add_argument("--http-port", type=int, default=8080, help="the gateway's port on 127.0.0.1")
    p.add_argument("--workers", type=int, default=2, help="planner worker processes")
    p.add_argument("--robots", type=int, default=3, help="simulated robots")
    p.add_argument("--seed", type=int, default=7, help="seed of the bundled warehouse")
    p.add_argument("--data-dir", type=Path, default=Path(".prefleet"), help="SQLite file, logs, robot records")
    p.add_argument("--metrics-base", type=int, default=9100, help="first Prometheus port (0: no metrics ports)")
    p.add_argument("--gateway-config", type=Path, default=None, help="token file for the gateway")
    p.add_argument("--log-level", default="INFO")
    p.set_defaults(run=run)


def _metrics(base: int, offset: int) -> list[str]:
    return ["--metrics-port", str(base + offset)] if base else []


def seed_site(session: zenoh.Session, site: str, seed: int, robots: int, timeout: float = 30.0) -> str:
    """Load the warehouse and its sample spec once; assign robots to sample tasks if none are."""
    wh = generate_warehouse(WarehouseConfig(seed=seed, n_tasks=max(robots, 1)))
    call = BusClient(session, site, timeout)
    h = call(ops.MAP_PUT, st.MapPut(map=GridMsg.of(wh.grid))).map_hash
    with contextlib.suppress(AlreadyExists):  # loaded by an earlier bring-up
        create = st.SpecCreate(
            spec_id=SPEC_ID,
            map_hash=h,
            geojson=spec_to_geojson(wh.spec),
            author="prefleet up",
            message="bundled sample",
        )
        call(ops.SPEC_CREATE, create)
    try:
        call(ops.FLEET_GET, st.FleetGet(name=defaults.FLEET_DOC))
    except NotFound:
        doc = st.FleetDoc(
            assignments=[
                st.AssignmentMsg(robot_id=f"robot-{k + 1}", spec_id=SPEC_ID, task=TaskMsg.of(t))
                for k, t in enumerate(wh.tasks[:robots])
            ]
        )
        call(ops.FLEET_PUT, st.FleetPut(name=defaults.FLEET_DOC, doc=doc))
    call(ops.ROBOTS_REFRESH, ln.RobotsRefresh(spec_id=SPEC_ID), timeout=120)
    return h


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    shutdown = Shutdown()
    data = args.data_dir.resolve()
    logs = data / "logs"
    bus = ["--site", args.site, "--connect", f"tcp/127.0.0.1:{args.port}", "--log-level", args.log_level]
    procs: list[Proc] = []
    started = time.monotonic()
    with (
        zenoh.open(router_config(args.port, args.site).zenoh_config()),
        zenoh.open(client_config(args.port, args.site).zenoh_config()) as session,
    ):
        try:

            def launch(name: str, argv: list[str], service: str, instance: str) -> tuple[Proc, str, str]:
                proc = spawn(name, [*argv, *bus], log_dir=logs)
                procs.append(proc)
                return proc, service, instance

            first = launch(
                "spec_store",
                ["spec-store", "--data-dir", str(data), *_metrics(args.metrics_base, 1)],
                "spec_store",
                "main",
            )
            wait_alive(session, args.site, first[1], first[2], timeout=60, proc=first[0])
            rest = [
                launch(
                    f"planner-{k}",
                    ["planner", "--id", f"worker-{k}", *_metrics(args.metrics_base, 1 + k)],
                    "planner",
                    f"worker-{k}",
                )
                for k in range(1, args.workers + 1)
            ]
            rest.append(
                launch("learner", ["learner", *_metrics(args.metrics_base, 2 + args.workers)], "learner", "main")
            )
            rest.append(
                launch(
                    "robots",
                    ["robots", "--count", str(args.robots), "--record", str(data / "robot-paths.jsonl")],
                    "robots",
                    "robot",
                )
            )
            gw = ["gateway", "--port", str(args.http_port)]
            if args.gateway_config is not None:
                gw += ["--config", str(args.gateway_config)]
            procs.append(spawn("gateway", [*gw, *bus], log_dir=logs))
            for proc, service, instance in rest:
                wait_alive(session, args.site, service, instance, timeout=60, proc=proc)
            seed_site(session, args.site, args.seed, args.robots)
            print(f"prefleet is up in {time.monotonic() - started:.1f} s (site {args.site})")
            print(f"  gateway     http://127.0.0.1:{args.http_port}  (API docs /docs, OpenAPI /openapi.json)")
            print(f"  bus         tcp/127.0.0.1:{args.port}  (router in this process)")
            if args.metrics_base:
                ports = ", ".join(str(args.metrics_base + k) for k in range(1, 3 + args.workers))
                print(f"  metrics     http://127.0.0.1:<port>/metrics on ports {ports}; gateway /metrics")
            print(f"  data, logs  {data}")
            if args.gateway_config is None:
                print("  tokens      " + ", ".join(f"{r}: {t}" for r, t in DEVELOPMENT_TOKENS.items()))
            print("Ctrl-C stops everything.", flush=True)
            while not shutdown.event.wait(0.5):
                for p in procs:
                    if p.popen.poll() is not None:
                        log.error("%s exited with %s; see %s", p.name, p.popen.returncode, p.log_path)
                        shutdown.event.set()
        finally:
            stop(procs, timeout=4.0)
    return 0
