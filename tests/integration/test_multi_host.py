"""The multi-host recipe of deploy/README.md on loopback: one secrets folder, bundles copied to
"hosts" (folders), ``prefleet router --secrets`` and services, then a rotation of passwords and of
the CA: what was rotated out is refused, the new bundles are accepted."""

from __future__ import annotations

import shutil
from pathlib import Path

import zenoh

from services.bus.config import Credentials, client_config
from services.cli import main
from services.launcher import Proc, spawn, stop, wait_alive
from tests.integration.conftest import free_port
from tests.integration.test_up import wait_for

SITE = "plant"
ROUTER_FILES = ("ca.pem", "router.pem", "router.key", "router.json", "passwords", "bus.json")


def copy_bundle(secrets: Path, host: Path, *names: str) -> Path:
    """What deploy/README.md copies to a host: the CA certificate and the user's three files."""
    host.mkdir(parents=True, exist_ok=True)
    for name in names:
        shutil.copy2(secrets / name, host / name)
    return host


def user_files(user: str) -> tuple[str, ...]:
    return ("ca.pem", f"{user}.pem", f"{user}.key", f"{user}.json")


def connects(port: int, credentials: Path) -> bool:
    try:
        conf = client_config(port, SITE, credentials=Credentials.load(credentials)).zenoh_config()
        zenoh.open(conf).close()  # type: ignore[no-untyped-call]
    except zenoh.ZError:
        return False
    return True


def test_several_hosts_with_rotated_passwords_and_ca(tmp_path: Path) -> None:
    secrets, port = tmp_path / "secrets", free_port()
    init = ["secrets", "init", "--dir", str(secrets), "--site", SITE, "--router-host", "127.0.0.1"]
    assert main([*init, "--robots", "dock=robot-1,robot-2", "--listen", f"tls/127.0.0.1:{port}"]) == 0
    router_host = copy_bundle(secrets, tmp_path / "router-host", *ROUTER_FILES)
    store_host = copy_bundle(secrets, tmp_path / "store-host", *user_files("spec_store"))
    ops = copy_bundle(secrets, tmp_path / "ops", *user_files("admin"))
    bus = ["--site", SITE, "--connect", f"tls/127.0.0.1:{port}"]
    procs: list[Proc] = []

    def start_router(*how: str) -> Proc:
        procs.append(spawn("router", ["router", *how], log_dir=tmp_path / "logs"))
        wait_for(lambda: connects(port, ops / "admin.json"), 60, "the router")
        return procs[-1]

    def start_store() -> Proc:
        creds = ["--credentials", str(store_host / "spec_store.json")]
        procs.append(spawn("spec_store", ["spec-store", "--data-dir", str(tmp_path), *bus, *creds]))
        return procs[-1]

    def alive_as(admin_dir: Path, store: Proc) -> None:
        admin = client_config(port, SITE, credentials=Credentials.load(admin_dir / "admin.json"))
        with zenoh.open(admin.zenoh_config()) as session:
            wait_alive(session, SITE, "spec_store", "main", timeout=60, proc=store)

    listen = ["--listen", f"tls/127.0.0.1:{port}"]
    try:
        router = start_router("--secrets", str(router_host), *listen)
        store = start_store()
        alive_as(ops, store)

        old = copy_bundle(secrets, tmp_path / "old", *user_files("admin"))
        assert main(["secrets", "rotate", "--dir", str(secrets), "--passwords"]) == 0
        stop([router, store])
        copy_bundle(secrets, router_host, *ROUTER_FILES)
        copy_bundle(secrets, ops, *user_files("admin"))
        router = start_router("--secrets", str(router_host), *listen)
        assert not connects(port, old / "admin.json")  # the old password is refused
        assert not connects(port, store_host / "spec_store.json")  # until the host gets its new bundle
        copy_bundle(secrets, store_host, *user_files("spec_store"))
        assert connects(port, store_host / "spec_store.json")

        store = start_store()  # it runs on through the rotation of the CA
        alive_as(ops, store)
        old_ca = copy_bundle(secrets, tmp_path / "old-ca", *user_files("spec_store"))

        # A new CA; this time the router runs the generated router.json5 (also zenohd's format).
        # The new files reach the hosts first: a running service reads its certificate files
        # again when it reconnects, so it comes back after the router's restart by itself.
        assert main(["secrets", "rotate", "--dir", str(secrets), "--ca", *listen]) == 0
        copy_bundle(secrets, store_host, *user_files("spec_store"))
        stop([router])
        copy_bundle(secrets, ops, *user_files("admin"))
        router = start_router("--config", str(secrets / "router.json5"))
        assert not connects(port, old_ca / "spec_store.json")  # certificates of the old CA
        alive_as(ops, store)  # the same process, reconnected with its new certificate
        assert store.popen.poll() is None
    finally:
        stop(procs)
