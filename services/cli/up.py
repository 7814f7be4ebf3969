"""``prefleet up``: the whole fleet on one machine (the embedded default).

Opens a router-mode Zenoh session on 127.0.0.1 (no broker to install), starts spec_store,
planner workers, the learner, the gateway and simulated robots as child processes, loads the
bundled warehouse with its sample specification, assigns the robots to sample tasks, prints
the URLs, restarts a child that dies, and on Ctrl-C or SIGTERM stops every child within 5 s.

The bus is secured as a multi-host one: on first start a CA, a certificate and a password per
service user are generated in ``<data-dir>/secrets`` (reused afterwards); the router accepts
mutual-TLS links with a password login only and enforces the access rules of each role.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

import zenoh

from services.bus import acl, security
from services.bus.config import client_config, router_config
from services.bus.rpc import LEARNER_TIMEOUT_S, BusClient
from services.gateway.config import DEVELOPMENT_TOKENS, load_config
from services.launcher import CrashLoop, Proc, Supervisor, stop, wait_alive
from services.logs import add_log_arguments, setup_logging
from services.runtime import (
    CHECKED_BY_SUPERVISOR,
    Shutdown,
    check_free,
    exit_now,
    hold_folder,
    log,
)
from services.spec_store.main import check_database
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.common import GridMsg, TaskMsg
from shared.errors import AlreadyExists, InvalidInput, NotFound
from shared.learning import defaults
from shared.rules.geojson import spec_to_geojson
from shared.sites.warehouse import WarehouseConfig, generate_warehouse

SPEC_ID = "warehouse"
ROBOTS_USER = "robots"  # the simulated robots' process: one bus user for all of its robots


def add_parser(sub: Any, help_text: str) -> None:
    p = sub.add_parser("up", help=help_text)
    p.add_argument(
        "--site",
        default="default",
        help="site id: the <site> segment of every bus key (the bundled warehouse is loaded whatever it is;"
        " `prefleet import` adds a site's own map)",
    )
    p.add_argument("--port", type=int, default=7447, help="the router's port on 127.0.0.1")
    p.add_argument("--http-port", type=int, default=8080, help="the gateway's port on 127.0.0.1")
    p.add_argument("--workers", type=int, default=2, help="planner worker processes")
    p.add_argument("--robots", type=int, default=3, help="simulated robots")
    p.add_argument("--seed", type=int, default=7, help="seed of the bundled warehouse")
    p.add_argument("--data-dir", type=Path, default=Path(".prefleet"), help="SQLite file, logs, robot records")
    p.add_argument(
        "--metrics-base", type=int, default=9100, help="Prometheus ports from this one + 1 on (0: no metrics ports)"
    )
    p.add_argument("--gateway-config", type=Path, default=None, help="token file for the gateway")
    add_log_arguments(p, every_process=True)
    p.set_defaults(run=run)


def metrics_ports(base: int, workers: int) -> dict[str, int]:
    """Which child serves its metrics on which port: spec_store on ``base + 1``, then each planner
    worker, then the learner (none with ``base`` 0; the gateway's are on its HTTP port)."""
    if not base:
        return {}
    names = ["spec_store", *(f"planner-{k}" for k in range(1, workers + 1)), "learner"]
    return {name: base + k for k, name in enumerate(names, start=1)}


def _metrics(ports: dict[str, int], child: str) -> list[str]:
    return ["--metrics-port", str(ports[child])] if child in ports else []


def seed_site(session: zenoh.Session, site: str, seed: int, robots: int, timeout: float = 30.0) -> str:
    """Load the warehouse and its sample spec once; assign robots to sample tasks if none are."""
    wh = generate_warehouse(WarehouseConfig(seed=seed, n_tasks=max(robots, 1)))
    call = BusClient(session, site, timeout, user="admin")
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
    call(ops.ROBOTS_REFRESH, ln.RobotsRefresh(spec_id=SPEC_ID), timeout=LEARNER_TIMEOUT_S)
    return h


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level, args.log_format)
    metrics = metrics_ports(args.metrics_base, args.workers)
    check_free({"--port": [args.port], "--http-port": [args.http_port], "--metrics-base": list(metrics.values())})
    if args.gateway_config is not None:  # refused now, not by a gateway restarted until the fleet stops
        load_config(args.gateway_config)
    shutdown = Shutdown()
    os.umask(0o077)  # the database, session logs and robot records are this user's only (children inherit it)
    data = args.data_dir.resolve()
    hold_folder(data, "--data-dir", "up")  # another fleet on this folder is refused before anything starts
    try:
        data.chmod(0o700)  # a data directory made before is closed too
    except OSError as exc:
        raise InvalidInput("--data-dir", f"a folder this user owns ({exc.strerror})", str(data)) from None
    check_database(data)  # a newer prefleet's database is refused before anything starts
    logs = data / "logs"
    robots = [f"robot-{k}" for k in range(1, args.robots + 1)]
    hosts = ("127.0.0.1", "localhost")
    store, written = security.ensure(data / "secrets", users=[*acl.SERVICE_USERS, ROBOTS_USER], router_hosts=hosts)
    security.write_manifest(store, site=args.site, robot_groups={ROBOTS_USER: robots}, hosts=hosts)
    if written:
        log.info("bus secrets written in %s: %s", store.directory, ", ".join(written))
    for user in [*acl.SERVICE_USERS, ROBOTS_USER]:  # checked once here, for every child and its restarts
        security.check_bundle(store.credentials(user))
    os.environ[CHECKED_BY_SUPERVISOR] = str(store.directory.resolve())
    router = router_config(
        args.port,
        args.site,
        credentials=store.credentials("router"),
        auth=store.router_auth(args.site, {ROBOTS_USER: robots}),
    )
    admin = client_config(args.port, args.site, credentials=store.credentials("admin"))
    bus = [
        "--site",
        args.site,
        "--connect",
        admin.connect[0],
        "--log-level",
        args.log_level,
        "--log-format",
        args.log_format,
    ]
    supervisor = Supervisor(log_dir=logs)
    started = time.monotonic()
    code = 0
    with zenoh.open(router.zenoh_config()), zenoh.open(admin.zenoh_config()) as session:
        try:

            def launch(name: str, argv: list[str], user: str) -> Proc:
                return supervisor.start(name, [*argv, *bus, "--credentials", str(store.credentials_file(user))])

            first = launch(
                "spec_store", ["spec-store", "--data-dir", str(data), *_metrics(metrics, "spec_store")], "spec_store"
            )
            wait_alive(session, args.site, "spec_store", "main", timeout=60, proc=first)
            rest = [
                (
                    launch(
                        f"planner-{k}",
                        ["planner", "--id", f"worker-{k}", *_metrics(metrics, f"planner-{k}")],
                        "planner",
                    ),
                    "planner",
                    f"worker-{k}",
                )
                for k in range(1, args.workers + 1)
            ]
            rest.append(
                (
                    launch("learner", ["learner", *_metrics(metrics, "learner")], "learner"),
                    "learner",
                    "main",
                )
            )
            record = ["--record", str(data / "robot-paths.jsonl")]
            rest.append(
                (launch("robots", ["robots", "--count", str(args.robots), *record], ROBOTS_USER), "robots", robots[0])
            )
            gw = ["gateway", "--port", str(args.http_port)]
            if args.gateway_config is not None:
                gw += ["--config", str(args.gateway_config)]
            launch("gateway", gw, "gateway")
            # run as a service (no terminal: systemd's ExecReload=kill -HUP $MAINPID), SIGHUP reloads the
            # gateway's token file; in a terminal it keeps meaning the terminal is gone (everything stops)
            reloads = args.gateway_config is not None and not sys.stdin.isatty()
            if reloads:
                signal.signal(signal.SIGHUP, lambda *_: reload_gateway(supervisor.procs))
            for proc, service, instance in rest:
                wait_alive(session, args.site, service, instance, timeout=60, proc=proc)
            seed_site(session, args.site, args.seed, args.robots)
            print(f"prefleet is up in {time.monotonic() - started:.1f} s (site {args.site})")
            print(f"  gateway     http://127.0.0.1:{args.http_port}  (API docs /docs, OpenAPI /openapi.json)")
            print(f"  bus         {admin.connect[0]}  (router in this process; mutual TLS, a login per service)")
            if metrics:
                ports = ", ".join(f"{name} {port}" for name, port in metrics.items())
                print(f"  metrics     http://127.0.0.1:<port>/metrics: {ports}; gateway /metrics")
            print(f"  data, logs  {data}")
            print(f"  bus secrets {store.directory}")
            if args.gateway_config is None:
                print("  tokens      " + ", ".join(f"{r}: {t}" for r, t in DEVELOPMENT_TOKENS.items()))
            else:
                how = f"kill -HUP {os.getpid()}" if reloads else "kill -HUP <the gateway's pid>"
                print(f"  tokens      {args.gateway_config} ({how} reloads it)")
            print("Ctrl-C stops everything.", flush=True)
            while not shutdown.event.is_set():
                due = supervisor.poll()  # restarts children that died; None: nothing pending
                # CPython runs signal handlers on the main thread only when it runs, so it wakes
                # at least every 0.5 s (a signal caught by a Zenoh thread would wait otherwise).
                shutdown.wake.wait(min(due, 0.5) if due is not None else 0.5)
                shutdown.wake.clear()
        except CrashLoop as exc:
            print(f"prefleet: {exc.message}", file=sys.stderr, flush=True)
            code = 1
        finally:
            stop(supervisor.procs)
    exit_now(code)  # children stopped, sessions closed: skip the interpreter's slow teardown


def reload_gateway(procs: list[Proc]) -> None:
    """SIGHUP to ``up``: passed on to the gateway, which reads its token file again (a signal
    handler: it only sends a signal, taking no lock)."""
    for p in procs:
        if p.name == "gateway" and p.popen.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(p.popen.pid, signal.SIGHUP)
