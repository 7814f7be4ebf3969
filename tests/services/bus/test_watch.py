"""RouterWatch on a real Zenoh router on loopback: the loss of the router, the reminder while
there is none, and its return are each one line in the log."""

from __future__ import annotations

import logging

import pytest
import zenoh

from services.bus.config import client_config, router_config
from services.bus.watch import RouterWatch
from tests.integration.conftest import free_port, wait_for


def said(caplog: pytest.LogCaptureFixture, text: str) -> list[str]:
    return [r.getMessage() for r in caplog.records if text in r.getMessage()]


def test_the_loss_of_the_router_a_reminder_and_its_return_are_logged(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, logger="prefleet")
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    router = zenoh.open(router_config(port).zenoh_config())
    with zenoh.open(client_config(port).zenoh_config()) as session:
        watch = RouterWatch(session, [endpoint], still_s=0.3, again_s=0.3)
        try:
            wait_for(lambda: watch.connected, 10, "the router seen")
            assert not caplog.records  # the router there at the start is no news
            router.close()  # type: ignore[no-untyped-call]
            wait_for(lambda: said(caplog, "still no router"), 30, "the reminder")
            assert said(caplog, "lost the router") == [f"bus: lost the router ({endpoint}); reconnecting"]
            assert not watch.connected and endpoint in said(caplog, "still no router")[0]
            assert "--credentials" in said(caplog, "still no router")[0]
            router = zenoh.open(router_config(port).zenoh_config())
            wait_for(lambda: said(caplog, "connected to the router again"), 30, "the router back")
            assert watch.connected
            assert said(caplog, "connected to the router again")[0].startswith(
                f"bus: connected to the router again ({endpoint}) after "
            )
            reminders = len(said(caplog, "still no router"))
        finally:
            watch.close()
            router.close()  # type: ignore[no-untyped-call]
    assert len(said(caplog, "still no router")) == reminders  # none once it was back, none after close
