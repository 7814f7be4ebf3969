"""A service, the gateway and the robots whose router goes away and comes back say so in their logs.

They reconnected by themselves but logged nothing: with the router down (or refusing their
login after a password rotation) no log on any host said what was wrong, and the gateway's
lines named only the services it could not reach.
"""

from __future__ import annotations

from pathlib import Path

import httpx
import zenoh

from services.bus import acl, security
from services.bus.config import router_config
from services.gateway.config import DEVELOPMENT_TOKENS
from services.launcher import Proc, spawn, stop
from tests.integration.conftest import free_port, wait_for

SITE = "loss"


def test_the_loss_and_return_of_the_router_are_in_each_log(tmp_path: Path) -> None:
    port, http = free_port(), free_port()
    users = [*acl.SERVICE_USERS, "robots"]
    store, _ = security.ensure(tmp_path / "secrets", users=users, router_hosts=("127.0.0.1",))
    auth = store.router_auth(SITE, {"robots": ["robot-1"]})
    config = router_config(port, SITE, credentials=store.credentials("router"), auth=auth)
    endpoint = f"tls/127.0.0.1:{port}"

    def bus(user: str) -> list[str]:
        return ["--site", SITE, "--connect", endpoint, "--credentials", str(store.credentials_file(user))]

    def logged(proc: Proc, text: str) -> bool:
        return proc.log_path is not None and text in proc.log_path.read_text()

    router = zenoh.open(config.zenoh_config())
    procs = [
        spawn("spec_store", ["spec-store", "--data-dir", str(tmp_path / "data"), *bus("spec_store")], log_dir=tmp_path),
        spawn("gateway", ["gateway", "--port", str(http), *bus("gateway")], log_dir=tmp_path),
        spawn("robots", ["robots", "--count", "1", *bus("robots")], log_dir=tmp_path),
    ]
    try:
        ready = f"http://127.0.0.1:{http}/ready"

        def store_seen() -> bool:
            try:
                return bool(httpx.get(ready, timeout=2).json()["services"]["spec_store"])
            except httpx.TransportError:
                return False

        wait_for(store_seen, 60, "the gateway to see spec_store")
        wait_for(lambda: logged(procs[2], "listening on site"), 60, "the robots on the bus")
        router.close()  # type: ignore[no-untyped-call]
        lost = f"bus: lost the router ({endpoint}); reconnecting"
        for proc in procs:
            wait_for(lambda p=proc: logged(p, lost), 30, f"{proc.name} to log the loss")
        token = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['viewer']}"}
        down = httpx.get(f"http://127.0.0.1:{http}/specs", headers=token, timeout=30)  # it named spec_store
        assert down.status_code == 503 and "Retry-After" in down.headers, down.text
        assert down.json()["error"]["message"].startswith(f"the bus router ({endpoint}) is unavailable"), down.text
        router = zenoh.open(config.zenoh_config())
        back = f"bus: connected to the router again ({endpoint}) after "
        for proc in procs:
            wait_for(lambda p=proc: logged(p, back), 30, f"{proc.name} to log the return")
        wait_for(store_seen, 30, "the gateway to see spec_store again")
        for proc in procs:
            assert proc.log_path is not None and "Traceback" not in proc.log_path.read_text()
    finally:
        stop(procs)
        router.close()  # type: ignore[no-untyped-call]
