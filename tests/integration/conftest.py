"""Real parts: a Zenoh router on a free loopback port, service processes, SQLite in tmp_path.

The bus is secured as in production: mutual TLS, a password login per service user and the
router's access rules; the test's own session is the ``admin`` user.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import pytest
import zenoh

from services.bus import acl, security
from services.bus.config import client_config, router_config
from services.bus.rpc import BusClient
from services.launcher import Proc, spawn, stop, wait_alive
from shared import keys
from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.common import GridMsg
from shared.rules.geojson import spec_to_geojson
from shared.sites.site import Site
from shared.sites.warehouse import WarehouseConfig, generate_warehouse
from tests.ports import PortTaken, free_port, on_a_free_port, taken  # noqa: F401 (free_port: imported from here)

SITE = "itest"
ROBOTS = tuple(f"robot-{k}" for k in range(1, 9))  # what the simulated robots' bus user may receive


def wait_for(check: Any, timeout: float, what: str) -> Any:
    """Poll ``check`` until it returns something truthy (for state that reaches a process asynchronously)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = check()
        if got:
            return got
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


@dataclass
class Fleet:
    port: int
    session: zenoh.Session
    tmp: Path
    secrets: security.Secrets
    procs: list[Proc] = field(default_factory=list)
    gateways: dict[int, Proc] = field(default_factory=dict)  # by port
    robot_groups: dict[str, tuple[str, ...]] = field(default_factory=lambda: {"robots": ROBOTS})

    def call(self, timeout: float = 10.0) -> BusClient:
        return BusClient(self.session, SITE, timeout, user="admin")

    def bus_args(self, user: str) -> list[str]:
        """Bus arguments of a service logged in as ``user``."""
        creds = str(self.secrets.credentials_file(user))
        return [
            "--site",
            SITE,
            "--connect",
            f"tls/127.0.0.1:{self.port}",
            "--credentials",
            creds,
            "--log-level",
            "INFO",
        ]

    @contextmanager
    def client(self, user: str) -> Iterator[zenoh.Session]:
        """A session of the test logged in as ``user`` (any bus user, e.g. to try what it may not)."""
        conf = client_config(self.port, SITE, credentials=self.secrets.credentials(user))
        with zenoh.open(conf.zenoh_config()) as session:
            yield session

    def start(self, name: str, argv: list[str], service: str, instance: str, env: dict[str, str] | None = None) -> Proc:
        proc = spawn(name, [*argv, *self.bus_args(service)], log_dir=self.tmp / "logs", env=env)
        self.procs.append(proc)
        wait_alive(self.session, SITE, service, instance, timeout=60, proc=proc)
        return proc

    def kill(self, proc: Proc, service: str, instance: str = "main") -> None:
        """SIGKILL ``proc`` and wait until the router has dropped its liveliness token, so that a
        service started next is waited for by its own token, not the dead one's."""
        os.kill(proc.popen.pid, signal.SIGKILL)
        self.gone(proc, service, instance)

    def gone(self, proc: Proc, service: str, instance: str = "main") -> None:
        """Wait until ``proc`` has exited and the router has dropped its liveliness token."""
        proc.popen.wait(timeout=30)
        key = keys.alive(SITE, service, instance)
        wait_for(
            lambda: not any(r.ok is not None for r in self.session.liveliness().get(key, timeout=0.5)),
            30,
            f"the token of the killed {service}/{instance} dropped",
        )

    def spec_store(self, metrics_port: int = 0) -> Proc:
        argv = ["spec-store", "--data-dir", str(self.tmp / "data"), "--metrics-port", str(metrics_port)]
        return self.start("spec_store", argv, "spec_store", "main")

    def learner(self, metrics_port: int = 0, env: dict[str, str] | None = None) -> Proc:
        argv = ["learner", "--metrics-port", str(metrics_port)]
        return self.start("learner", argv, "learner", "main", env=env)

    def gateway(self, extra: list[str] | None = None, port: int | None = None) -> str:
        """Start the gateway on ``port`` (default: a free one, another if it was taken meanwhile);
        returns its base URL once /health answers."""
        if port is None:
            return on_a_free_port(lambda p: self._gateway(extra, p, chosen=True))
        return self._gateway(extra, port)

    def _gateway(self, extra: list[str] | None, port: int, *, chosen: bool = False) -> str:
        proc = spawn(
            "gateway",
            ["gateway", "--port", str(port), *(extra or []), *self.bus_args("gateway")],
            log_dir=self.tmp / "logs",
        )
        self.procs.append(proc)
        self.gateways[port] = proc
        url = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if proc.popen.poll() is not None:
                text = proc.log_path.read_text(errors="replace") if proc.log_path else ""
                if chosen and taken(text):  # its port was bound by another test: one more, on another
                    self.gateways.pop(port, None)
                    raise PortTaken(port)
                raise AssertionError(f"gateway exited: {text}")
            try:
                if httpx.get(f"{url}/health", timeout=1).status_code == 200:
                    return url
            except httpx.TransportError:
                time.sleep(0.2)
        raise AssertionError("gateway did not start")

    def kill_gateway(self, url: str) -> None:
        """SIGKILL the gateway serving ``url`` (its open event streams drop) and wait for it to end."""
        proc = self.gateways.pop(int(url.rsplit(":", 1)[1]))
        os.kill(proc.popen.pid, signal.SIGKILL)
        proc.popen.wait(timeout=10)

    def robots(self, count: int, record: Path, extra: tuple[str, ...] = ()) -> Proc:
        assert count <= len(ROBOTS), "the robots' bus user may receive the paths of ROBOTS only"
        argv = ["robots", "--count", str(count), "--record", str(record), *extra]
        return self.start("robots", argv, "robots", ROBOTS[0])  # a robot's token: it listens

    def planner(self, worker_id: str) -> Proc:
        return self.start(f"planner-{worker_id}", ["planner", "--id", worker_id], "planner", worker_id)


@contextmanager
def open_fleet(tmp: Path, robot_users: dict[str, tuple[str, ...]] | None = None) -> Iterator[Fleet]:
    """A secured router on a free loopback port and an admin session; every process started is stopped after.

    ``robot_users``: bus users of robots besides ``robots`` (ROBOTS), e.g. ``{"robot-9": ("robot-9",)}``."""
    groups = {"robots": ROBOTS, **(robot_users or {})}
    users = [*acl.SERVICE_USERS, *groups]
    store, _ = security.ensure(tmp / "secrets", users=users, router_hosts=("127.0.0.1",))

    def open_router(port: int) -> tuple[int, zenoh.Session]:
        router = router_config(
            port, SITE, credentials=store.credentials("router"), auth=store.router_auth(SITE, groups)
        )
        try:
            return port, zenoh.open(router.zenoh_config())
        except zenoh.ZError as exc:
            if taken(str(exc)):  # bound by another test since free_port released it
                raise PortTaken(port) from exc
            raise

    port, router = on_a_free_port(open_router)
    admin = client_config(port, SITE, credentials=store.credentials("admin"))
    with router, zenoh.open(admin.zenoh_config()) as session:
        f = Fleet(port, session, tmp, store, robot_groups=groups)
        try:
            yield f
        finally:
            stop(f.procs)


@pytest.fixture
def fleet(tmp_path: Path) -> Iterator[Fleet]:
    with open_fleet(tmp_path) as f:
        yield f


SITE_CFG = WarehouseConfig(width_m=36.0, height_m=24.0, seed=5, n_tasks=6)


def store_site(fleet: Fleet, spec_id: str = "wh") -> tuple[str, Site]:
    """Put the test warehouse's map and sample spec (version 1) into spec_store."""
    site = generate_warehouse(SITE_CFG)
    call = fleet.call()
    h = call(ops.MAP_PUT, st.MapPut(map=GridMsg.of(site.grid))).map_hash
    spec = st.SpecCreate(spec_id=spec_id, map_hash=h, geojson=spec_to_geojson(site.spec), author="t", message="m")
    call(ops.SPEC_CREATE, spec)
    return h, site


# -- the terminal's browser tests (tests/integration/test_terminal*.py) ------------------------------
# One fleet per module (each test starts from its own specification), one Chromium per module, and
# a fresh logged-in browser context per role and test.


@pytest.fixture(scope="module")
def terminal(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    from tests.integration.terminal_support import terminal_fleet

    yield from terminal_fleet(tmp_path_factory.mktemp(request.module.__name__.rsplit(".", 1)[-1]))


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    from tests.integration.terminal_support import chromium

    yield from chromium(pytest.importorskip("playwright.sync_api"))


@pytest.fixture
def page_for(browser: Any, terminal: Any) -> Iterator[Any]:
    from tests.integration.terminal_support import Pages

    pages = Pages(browser, terminal)
    yield pages
    pages.close()
