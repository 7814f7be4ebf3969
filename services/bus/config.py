"""Bus configuration, built once from the command line and passed down."""

from __future__ import annotations

import json
from dataclasses import dataclass

import zenoh

from shared.errors import InvalidInput
from shared.keys import check_id

MODES = ("client", "peer", "router")


@dataclass(frozen=True)
class BusConfig:
    """How a process joins the bus.

    Attributes
    ----------
    site:
        The site segment of every key.
    mode:
        Zenoh session mode; services are clients of a router by default.
    connect, listen:
        Zenoh endpoints such as ``tcp/127.0.0.1:7447``.
    timeout_s:
        Default time to wait for a reply.
    """

    site: str = "default"
    mode: str = "client"
    connect: tuple[str, ...] = ("tcp/127.0.0.1:7447",)
    listen: tuple[str, ...] = ()
    timeout_s: float = 10.0

    def __post_init__(self) -> None:
        check_id("site", self.site)
        if self.mode not in MODES:
            raise InvalidInput("mode", "client, peer or router", self.mode)
        for ep in (*self.connect, *self.listen):
            if "/" not in ep:
                raise InvalidInput("endpoint", "a Zenoh endpoint like tcp/127.0.0.1:7447", ep)
        if not self.timeout_s > 0:
            raise InvalidInput("timeout_s", "a positive number of seconds", self.timeout_s)

    def zenoh_config(self) -> zenoh.Config:
        """The Zenoh configuration: the given mode and endpoints, multicast scouting and shared memory off."""
        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps(self.mode))
        conf.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        conf.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        conf.insert_json5("scouting/multicast/enabled", "false")
        # Shared memory would hand big payloads between processes of one host without copies, but each
        # session then keeps a pool of about 40 MiB; prefleet's messages are small msgpack documents.
        conf.insert_json5("transport/shared_memory/enabled", "false")
        return conf


def router_config(port: int, site: str = "default", host: str = "127.0.0.1") -> BusConfig:
    """A router-mode session listening on ``host:port``: the embedded default's broker."""
    return BusConfig(site=site, mode="router", connect=(), listen=(f"tcp/{host}:{port}",))


def client_config(port: int, site: str = "default", host: str = "127.0.0.1", timeout_s: float = 10.0) -> BusConfig:
    return BusConfig(site=site, mode="client", connect=(f"tcp/{host}:{port}",), timeout_s=timeout_s)
