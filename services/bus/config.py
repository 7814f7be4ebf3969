"""Bus configuration, built once from the command line and passed down."""

from __future__ import annotations

import json
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zenoh

from shared.errors import InvalidInput
from shared.keys import check_id

MODES = ("client", "peer", "router")
LOOPBACK_HOSTS = ("127.", "localhost", "[::1]")


def check_private(path: Path, field: str) -> None:
    """Refuse a secret file (a password, a private key) that others than its owner may read."""
    mode = path.stat().st_mode
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise InvalidInput(field, "a file only its owner may read (chmod 600)", f"mode {oct(mode)[-3:]} of {path}")


@dataclass(frozen=True)
class Credentials:
    """Who a process is on the bus: a password login and a client certificate (mTLS).

    Attributes
    ----------
    user, password:
        The Zenoh user/password login; the user is also the certificate's common name.
    root_ca:
        The certificate authority that signed the router's certificate (and every other one).
    cert, key:
        This user's certificate and private key (PEM), presented to the router.
    """

    user: str
    password: str = field(repr=False)
    root_ca: Path
    cert: Path
    key: Path

    @classmethod
    def load(cls, path: Path) -> Credentials:
        """Read a credentials file (JSON; paths relative to the file) that only its owner can read."""
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise InvalidInput("credentials", "a readable JSON credentials file", f"{path}: {exc}") from None
        check_private(path, "credentials")
        if not isinstance(doc, dict):
            raise InvalidInput("credentials", "a JSON object", type(doc).__name__)
        fields = {}
        for name in ("user", "password", "root_ca", "cert", "key"):
            value = doc.get(name)
            if not isinstance(value, str) or not value or (":" in value and name in ("user", "password")):
                raise InvalidInput(f"credentials.{name}", "a non-empty string without ':'", value)
            fields[name] = value
        base = path.parent
        key = base / fields["key"]
        if key.exists():  # a missing key is Zenoh's to report when the session opens
            check_private(key, "credentials.key")
        return cls(
            user=fields["user"],
            password=fields["password"],
            root_ca=base / fields["root_ca"],
            cert=base / fields["cert"],
            key=key,
        )

    def to_json(self, base: Path) -> str:
        """The file form, with paths relative to ``base`` (the file's folder)."""
        doc = {
            "user": self.user,
            "password": self.password,
            "root_ca": str(self.root_ca.relative_to(base)),
            "cert": str(self.cert.relative_to(base)),
            "key": str(self.key.relative_to(base)),
        }
        return json.dumps(doc, indent=2) + "\n"


@dataclass(frozen=True)
class RouterAuth:
    """What a router adds to its own credentials: the logins it accepts and the access rules.

    Attributes
    ----------
    dictionary:
        The ``user:password`` file of every bus user (Zenoh ``dictionary_file``).
    access_control:
        The JSON of Zenoh's ``access_control`` section (see :mod:`services.bus.acl`).
    """

    dictionary: Path
    access_control: str = field(repr=False)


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
        Zenoh endpoints such as ``tls/127.0.0.1:7447``.
    timeout_s:
        Default time to wait for a reply.
    credentials:
        The process's bus user; with them every link is mutual TLS and logs in by password.
        Without them only plain links on this machine are accepted (tests of the bus itself).
    router_auth:
        A router's accepted logins and access rules (router mode only, with credentials).
    """

    site: str = "default"
    mode: str = "client"
    connect: tuple[str, ...] = ("tcp/127.0.0.1:7447",)
    listen: tuple[str, ...] = ()
    timeout_s: float = 10.0
    credentials: Credentials | None = None
    router_auth: RouterAuth | None = None

    def __post_init__(self) -> None:
        check_id("site", self.site)
        if self.mode not in MODES:
            raise InvalidInput("mode", "client, peer or router", self.mode)
        for ep in (*self.connect, *self.listen):
            if "/" not in ep:
                raise InvalidInput("endpoint", "a Zenoh endpoint like tls/127.0.0.1:7447", ep)
            protocol, address = ep.split("/", 1)
            if self.credentials is not None and protocol != "tls":
                raise InvalidInput("endpoint", "a tls/ endpoint (a bus with credentials uses TLS only)", ep)
            if self.credentials is None and (protocol == "tls" or not address.startswith(LOOPBACK_HOSTS)):
                raise InvalidInput("credentials", f"a credentials file (--credentials) to use {ep}", None)
        if not self.timeout_s > 0:
            raise InvalidInput("timeout_s", "a positive number of seconds", self.timeout_s)
        if self.router_auth is not None and (self.mode != "router" or self.credentials is None):
            raise InvalidInput("router_auth", "router mode with the router's credentials", self.mode)

    @property
    def user(self) -> str:
        """The bus user this process calls as (``local`` on a bus without logins)."""
        return self.credentials.user if self.credentials is not None else "local"

    def zenoh_config(self) -> zenoh.Config:
        """The Zenoh configuration: mode, endpoints, the security; multicast scouting and shared memory off."""
        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps(self.mode))
        conf.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        conf.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        conf.insert_json5("scouting/multicast/enabled", "false")
        for key, value in self.security_json().items():
            conf.insert_json5(key, json.dumps(value))
        # Shared memory would hand big payloads between processes of one host without copies, but each
        # session then keeps a pool of about 40 MiB; prefleet's messages are small msgpack documents.
        conf.insert_json5("transport/shared_memory/enabled", "false")
        return conf

    def security_json(self) -> dict[str, Any]:
        """The TLS, login and access-control entries of the Zenoh configuration, by path."""
        c = self.credentials
        if c is None:
            return {}
        tls: dict[str, Any] = {
            "root_ca_certificate": str(c.root_ca),
            "enable_mtls": True,
            "connect_private_key": str(c.key),
            "connect_certificate": str(c.cert),
        }
        usrpwd: dict[str, Any] = {"user": c.user, "password": c.password}
        out: dict[str, Any] = {"transport/link/protocols": ["tls"]}
        if self.router_auth is not None:
            tls |= {"listen_private_key": str(c.key), "listen_certificate": str(c.cert)}
            usrpwd["dictionary_file"] = str(self.router_auth.dictionary)
            out["access_control"] = json.loads(self.router_auth.access_control)
        out["transport/link/tls"] = tls
        out["transport/auth/usrpwd"] = usrpwd
        return out


def router_config(
    port: int,
    site: str = "default",
    host: str = "127.0.0.1",
    *,
    credentials: Credentials | None = None,
    auth: RouterAuth | None = None,
) -> BusConfig:
    """A router-mode session listening on ``host:port``: the embedded default's broker."""
    scheme = "tcp" if credentials is None else "tls"
    return BusConfig(
        site=site,
        mode="router",
        connect=(),
        listen=(f"{scheme}/{host}:{port}",),
        credentials=credentials,
        router_auth=auth,
    )


def client_config(
    port: int,
    site: str = "default",
    host: str = "127.0.0.1",
    timeout_s: float = 10.0,
    *,
    credentials: Credentials | None = None,
) -> BusConfig:
    scheme = "tcp" if credentials is None else "tls"
    return BusConfig(
        site=site, mode="client", connect=(f"{scheme}/{host}:{port}",), timeout_s=timeout_s, credentials=credentials
    )
