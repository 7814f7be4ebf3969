"""The bus' secrets in one folder: a CA, a certificate and a password per bus user.

Layout of the folder (0700; every file 0600)::

    ca.pem, ca.key          the certificate authority (keep ca.key on the machine that issues)
    <user>.pem, <user>.key  the user's certificate (common name = user) and private key
    <user>.json             the user's credentials file (``--credentials``): user, password, paths
    passwords               the router's Zenoh dictionary: one ``user:password`` line per user
    bus.json                what the router's access rules are built from: site, robot groups

:func:`ensure` creates what is missing and renews what expires soon, so the first start
generates everything and later starts reuse it; :func:`rotate` replaces passwords,
certificates or the whole CA on demand. The router's certificate is issued for the
``router_hosts`` the services connect to (DNS names or IP addresses).
"""

from __future__ import annotations

import datetime as dt
import json
import os
import secrets
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from services.bus import acl
from services.bus.config import Credentials, RouterAuth, check_private
from shared.errors import InvalidInput
from shared.keys import check_id

CA_DAYS = 3650
CERT_DAYS = 365
RENEW_WITHIN = dt.timedelta(days=30)
ROUTER_USER = "router"
ROUTER_LISTEN = "tls/0.0.0.0:7447"  # where a router of several hosts listens unless told otherwise


def write_private(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` readable by its owner only (0600), replacing it atomically."""
    tmp = path.with_name(f".{path.name}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        os.fchmod(fd, 0o600)
        os.write(fd, data)
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, path)


@dataclass(frozen=True)
class Secrets:
    """The secrets folder of one bus."""

    directory: Path

    def credentials_file(self, user: str) -> Path:
        return self.directory / f"{check_id('user', user)}.json"

    def credentials(self, user: str) -> Credentials:
        return Credentials.load(self.credentials_file(user))

    @property
    def dictionary(self) -> Path:
        return self.directory / "passwords"

    def manifest(self) -> dict[str, object]:
        path = self.directory / "bus.json"
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise InvalidInput("secrets", f"a folder made by `prefleet secrets init` ({path})", str(exc)) from None
        if not isinstance(doc, dict):
            raise InvalidInput("bus.json", "a JSON object", type(doc).__name__)
        return doc

    def router_auth(self, site: str, robot_groups: Mapping[str, Sequence[str]]) -> RouterAuth:
        """The router's logins (the dictionary, owner-only: it holds every password) and its access rules."""
        if self.dictionary.exists():
            check_private(self.dictionary, "passwords")
        return RouterAuth(self.dictionary, json.dumps(acl.access_control(site, robot_groups)))


def _read(path: Path, field: str, what: str) -> bytes:
    try:
        return path.read_bytes()
    except OSError as exc:
        expected = f"{what} ({path.name}, named by the credentials file: {exc.strerror})"
        raise InvalidInput(field, expected, str(path)) from None


def check_bundle(c: Credentials, now: dt.datetime | None = None) -> dt.datetime:
    """Refuse, before a session opens, a bundle the router would refuse without saying why.

    Zenoh reports a missing or unreadable file, an expired certificate, a certificate of another
    CA or another user only as a connection that failed (or, for another user's certificate, as a
    session whose every message the access rules drop). Returns when the certificate expires.
    """
    from services.bus import certs  # noqa: PLC0415 (the X.509 library, only where certificates are read or made)

    now = now or dt.datetime.now(dt.UTC)
    ca = _read(c.root_ca, "credentials.root_ca", "the CA certificate (ca.pem of the secrets folder)")
    pem = _read(c.cert, "credentials.cert", f"the certificate of {c.user}")
    key = _read(c.key, "credentials.key", f"the private key of {c.user}")
    try:
        name, start, end = certs.common_name(pem), certs.valid_from(pem), certs.expires(pem)
        signed, paired = certs.signed_by(pem, ca), certs.matches_key(pem, key)
    except (ValueError, TypeError, IndexError) as exc:
        raise InvalidInput("credentials", "PEM files made by `prefleet secrets init`", f"{c.cert}: {exc}") from None
    reissue = "re-issue it with `prefleet secrets rotate --certificates` and copy the user's files"
    if name != c.user:
        raise InvalidInput(
            "credentials.cert", f"the certificate of {c.user} (its common name), not of {name}", str(c.cert)
        )
    if now >= end:
        raise InvalidInput(
            "credentials.cert",
            f"a certificate valid now, not one that expired {end:%Y-%m-%d %H:%M} UTC ({reissue})",
            str(c.cert),
        )
    if now < start:
        raise InvalidInput(
            "credentials.cert",
            f"a certificate valid now, not from {start:%Y-%m-%d %H:%M} UTC (is this host's clock right?)",
            str(c.cert),
        )
    if not signed:
        raise InvalidInput(
            "credentials.root_ca",
            f"the CA that signed {c.cert.name} (ca.pem of the same secrets folder)",
            str(c.root_ca),
        )
    if not paired:
        raise InvalidInput(
            "credentials.key", f"the private key of {c.cert.name} (both from the same secrets folder)", str(c.key)
        )
    return end


def expiring_soon(end: dt.datetime, now: dt.datetime | None = None) -> bool:
    """Whether a certificate ending at ``end`` is within :data:`RENEW_WITHIN` of it (time to rotate)."""
    return end - (now or dt.datetime.now(dt.UTC)) < RENEW_WITHIN


def _due(cert: Path, ca_pem: bytes, hosts: Sequence[str], now: dt.datetime) -> bool:
    """A certificate is (re)issued when missing, expiring, from another CA, or not for ``hosts``."""
    from services.bus import certs  # noqa: PLC0415 (the X.509 library, only where certificates are read or made)

    if not cert.exists() or not cert.with_suffix(".key").exists():
        return True
    pem = cert.read_bytes()
    return (
        certs.expires(pem) - now < RENEW_WITHIN
        or not certs.signed_by(pem, ca_pem)
        or not set(hosts) <= certs.hosts_of(pem)
    )


def ensure(
    directory: Path,
    *,
    users: Sequence[str],
    router_hosts: Sequence[str],
    new_passwords: bool = False,
    new_certificates: bool = False,
    new_ca: bool = False,
) -> tuple[Secrets, list[str]]:
    """Create or renew the secrets of ``users`` (and the router's) in ``directory``.

    Returns the folder and what was written (file names), empty when everything was reused.
    ``new_*`` force a rotation: fresh passwords, freshly issued certificates, or a new CA
    (which re-issues every certificate).
    """
    from services.bus import certs  # noqa: PLC0415 (the X.509 library, only where certificates are read or made)

    if not router_hosts:
        raise InvalidInput("router_hosts", "at least one host name or address of the router", [])
    everyone = list(dict.fromkeys([*users, ROUTER_USER]))
    for u in everyone:
        check_id("user", u)
    directory.mkdir(parents=True, exist_ok=True)
    os.chmod(directory, 0o700)
    written: list[str] = []
    now = dt.datetime.now(dt.UTC)
    ca_pem_path, ca_key_path = directory / "ca.pem", directory / "ca.key"
    if new_ca or not ca_pem_path.exists() or certs.expires(ca_pem_path.read_bytes()) - now < RENEW_WITHIN:
        if ca_pem_path.exists() and not ca_key_path.exists():
            raise InvalidInput("ca.key", f"the CA's private key in {directory} to renew the CA", None)
        key_pem, cert_pem = certs.new_ca("prefleet bus CA", days=CA_DAYS)
        write_private(ca_key_path, key_pem)
        write_private(ca_pem_path, cert_pem)
        written += ["ca.key", "ca.pem"]
    ca_pem = ca_pem_path.read_bytes()
    lines = []
    for user in everyone:
        cert = directory / f"{user}.pem"
        hosts = list(router_hosts) if user == ROUTER_USER else []
        if new_certificates or _due(cert, ca_pem, hosts, now):
            if not ca_key_path.exists():
                raise InvalidInput("ca.key", f"the CA's private key in {directory} to issue {cert.name}", None)
            key_pem, cert_pem = certs.issue(ca_key_path.read_bytes(), ca_pem, user, days=CERT_DAYS, hosts=hosts)
            write_private(cert.with_suffix(".key"), key_pem)
            write_private(cert, cert_pem)
            written += [cert.with_suffix(".key").name, cert.name]
        creds_path = directory / f"{user}.json"
        password = None if new_passwords or not creds_path.exists() else Credentials.load(creds_path).password
        if password is None:
            password = secrets.token_urlsafe(24)
            creds = Credentials(user, password, ca_pem_path, cert, cert.with_suffix(".key"))
            write_private(creds_path, creds.to_json(directory).encode())
            written.append(creds_path.name)
        lines.append(f"{user}:{password}\n")
    dictionary = "".join(lines).encode()
    store = Secrets(directory)
    if not store.dictionary.exists() or store.dictionary.read_bytes() != dictionary:
        write_private(store.dictionary, dictionary)
        written.append(store.dictionary.name)
    return store, written


def write_manifest(
    store: Secrets,
    *,
    site: str,
    robot_groups: Mapping[str, Sequence[str]],
    hosts: Sequence[str],
    listen: Sequence[str] = (),
) -> None:
    """Record what the router's access rules are built from (``prefleet router --secrets``) and,
    with ``listen``, where the router listens (``router.json5`` and ``prefleet router``)."""
    acl.access_control(site, robot_groups)  # refuses bad groups before anything is written
    doc: dict[str, object] = {
        "site": site,
        "robot_groups": {k: list(v) for k, v in robot_groups.items()},
        "router_hosts": list(hosts),
    }
    if listen:
        doc["listen"] = list(listen)
    write_private(store.directory / "bus.json", (json.dumps(doc, indent=2) + "\n").encode())


def listen_of(manifest: Mapping[str, object]) -> list[str]:
    """Where the router listens: the manifest's endpoints, else :data:`ROUTER_LISTEN`."""
    listen = manifest.get("listen")
    if listen is None:
        return [ROUTER_LISTEN]
    if not isinstance(listen, list) or not listen or not all(isinstance(ep, str) for ep in listen):
        raise InvalidInput("bus.json listen", "a list of router endpoints such as tls/0.0.0.0:7447", listen)
    return [str(ep) for ep in listen]


def robot_groups_of(manifest: Mapping[str, object]) -> dict[str, list[str]]:
    groups = manifest.get("robot_groups", {})
    if not isinstance(groups, dict) or not all(isinstance(v, list) for v in groups.values()):
        raise InvalidInput("bus.json robot_groups", "an object of robot id lists", groups)
    return {str(k): [check_id("robot_id", str(r)) for r in v] for k, v in groups.items()}
