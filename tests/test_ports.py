"""A server started on a port another test bound since free_port released it is started again on a
fresh port: a real Zenoh router (as the fleet fixture opens it) on a port a socket holds."""

from __future__ import annotations

import json
import socket

import pytest
import zenoh

from tests import ports
from tests.ports import PortTaken, on_a_free_port, taken


def router_on(port: int) -> tuple[int, zenoh.Session]:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"router"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
    try:
        return port, zenoh.open(conf)
    except zenoh.ZError as exc:
        if taken(str(exc)):
            raise PortTaken(port) from exc
        raise


def test_a_router_whose_port_was_taken_meanwhile_starts_on_a_fresh_one(monkeypatch: pytest.MonkeyPatch) -> None:
    with socket.socket() as other:  # another test's server, on the port handed out first
        other.bind(("127.0.0.1", 0))
        other.listen()
        held = int(other.getsockname()[1])
        handed = iter([held])
        real = ports.free_port
        monkeypatch.setattr(ports, "free_port", lambda: next(handed, None) or real())
        with pytest.raises(PortTaken):
            router_on(held)  # as it was before: the fixture failed here
        handed = iter([held])
        port, router = on_a_free_port(router_on)
        with router:
            assert port != held
            with socket.create_connection(("127.0.0.1", port), timeout=5):
                pass  # it listens


def test_the_last_attempt_says_the_port_was_taken(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[int] = []

    def start(port: int) -> int:
        calls.append(port)
        raise PortTaken(port)

    with pytest.raises(PortTaken):
        on_a_free_port(start, attempts=3)
    assert len(calls) == 3
