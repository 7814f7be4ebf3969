"""The secrets folder: made on first use, reused after, renewed when due, rotated on demand."""

from __future__ import annotations

import datetime as dt
import stat
from collections.abc import Callable
from pathlib import Path

import pytest

from services.bus import certs, security
from shared.errors import InvalidInput

USERS = ("spec_store", "planner", "robots")
HOSTS = ("127.0.0.1", "localhost")


def mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_the_first_call_makes_everything_private_and_the_next_reuses_it(tmp_path: Path) -> None:
    store, written = security.ensure(tmp_path / "s", users=USERS, router_hosts=HOSTS)
    assert {"ca.pem", "ca.key", "passwords", "router.json", "planner.key", "robots.json"} <= set(written)
    assert mode(store.directory) == 0o700
    assert all(mode(p) == 0o600 for p in store.directory.iterdir())
    ca = (store.directory / "ca.pem").read_bytes()
    for user in (*USERS, security.ROUTER_USER):
        c = store.credentials(user)
        assert c.user == user and certs.common_name(c.cert.read_bytes()) == user
        assert certs.signed_by(c.cert.read_bytes(), ca)
    assert certs.hosts_of(store.credentials("router").cert.read_bytes()) == set(HOSTS)
    lines = store.dictionary.read_text().splitlines()
    assert sorted(lines) == sorted(f"{u}:{store.credentials(u).password}" for u in (*USERS, "router"))
    before = {p.name: p.read_bytes() for p in store.directory.iterdir()}
    again, written = security.ensure(tmp_path / "s", users=USERS, router_hosts=HOSTS)
    assert written == [] and {p.name: p.read_bytes() for p in again.directory.iterdir()} == before


@pytest.mark.parametrize("secret", ["planner.key", "passwords"])
def test_a_private_key_or_the_passwords_others_may_read_are_refused(tmp_path: Path, secret: str) -> None:
    """A bundle copied without its modes (scp without -p, a umask of 022) is refused, not used."""
    store, _ = security.ensure(tmp_path / "s", users=USERS, router_hosts=HOSTS)
    (store.directory / secret).chmod(0o644)
    field = "credentials.key" if secret == "planner.key" else "passwords"
    with pytest.raises(InvalidInput, match="chmod 600") as err:
        store.credentials("planner") if secret == "planner.key" else store.router_auth("s", {"robots": ["r1"]})
    assert err.value.field == field and err.value.message.startswith(
        f"{field}: expected a file only its owner may read (chmod 600), got 'mode 644 of /"
    )
    (store.directory / secret).chmod(0o600)
    assert store.credentials("planner").key == store.directory / "planner.key"
    assert store.router_auth("s", {"robots": ["r1"]}).dictionary == store.dictionary


def test_passwords_differ_between_users_and_rotate_on_demand(tmp_path: Path) -> None:
    store, _ = security.ensure(tmp_path, users=USERS, router_hosts=HOSTS)
    old = {u: store.credentials(u).password for u in USERS}
    assert len(set(old.values())) == len(USERS) and min(len(p) for p in old.values()) >= 24
    cert = store.credentials("planner").cert.read_bytes()
    store, written = security.ensure(tmp_path, users=USERS, router_hosts=HOSTS, new_passwords=True)
    assert all(store.credentials(u).password != old[u] for u in USERS) and "passwords" in written
    assert store.credentials("planner").cert.read_bytes() == cert  # certificates kept


def test_a_new_ca_reissues_every_certificate(tmp_path: Path) -> None:
    store, _ = security.ensure(tmp_path, users=USERS, router_hosts=HOSTS)
    old_ca = (tmp_path / "ca.pem").read_bytes()
    password = store.credentials("planner").password
    store, _ = security.ensure(tmp_path, users=USERS, router_hosts=HOSTS, new_ca=True)
    ca = (tmp_path / "ca.pem").read_bytes()
    assert ca != old_ca and store.credentials("planner").password == password
    for user in (*USERS, "router"):
        pem = store.credentials(user).cert.read_bytes()
        assert certs.signed_by(pem, ca) and not certs.signed_by(pem, old_ca)


def test_a_certificate_expiring_soon_or_for_other_hosts_is_reissued(tmp_path: Path) -> None:
    security.ensure(tmp_path, users=USERS, router_hosts=HOSTS)
    ca_key, ca = (tmp_path / "ca.key").read_bytes(), (tmp_path / "ca.pem").read_bytes()
    key, short = certs.issue(ca_key, ca, "planner", days=3)
    (tmp_path / "planner.key").write_bytes(key)
    (tmp_path / "planner.pem").write_bytes(short)
    _, written = security.ensure(tmp_path, users=USERS, router_hosts=(*HOSTS, "router.site-a"))
    assert set(written) == {"planner.key", "planner.pem", "router.key", "router.pem"}
    assert certs.expires((tmp_path / "planner.pem").read_bytes()) > certs.expires(short)
    assert "router.site-a" in certs.hosts_of((tmp_path / "router.pem").read_bytes())


def test_without_the_ca_key_nothing_new_can_be_issued(tmp_path: Path) -> None:
    security.ensure(tmp_path, users=USERS, router_hosts=HOSTS)
    (tmp_path / "ca.key").unlink()
    security.ensure(tmp_path, users=USERS, router_hosts=HOSTS)  # nothing due: fine without it
    with pytest.raises(InvalidInput, match=r"ca\.key"):
        security.ensure(tmp_path, users=(*USERS, "gateway"), router_hosts=HOSTS)


def test_bad_users_and_no_router_host_are_refused(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match="user"):
        security.ensure(tmp_path, users=["bad/user"], router_hosts=HOSTS)
    with pytest.raises(InvalidInput, match="router_hosts"):
        security.ensure(tmp_path, users=USERS, router_hosts=())


def test_a_bundle_the_router_would_refuse_is_refused_naming_the_file(tmp_path: Path) -> None:
    """Zenoh reports each of these only as a connection that failed (or, another user's
    certificate, as a session the access rules silence): the check names the file and why."""
    store, _ = security.ensure(tmp_path / "a", users=USERS, router_hosts=HOSTS)
    other, _ = security.ensure(tmp_path / "b", users=USERS, router_hosts=HOSTS)
    creds = store.credentials("planner")
    now = dt.datetime.now(dt.UTC)
    assert security.check_bundle(creds) == certs.expires(creds.cert.read_bytes())
    cases: dict[str, tuple[Callable[[], object], dt.datetime, str]] = {
        "expired": (lambda: None, now + dt.timedelta(days=400), r"credentials\.cert: .*expired .*rotate --cert"),
        "not yet valid": (lambda: None, now - dt.timedelta(days=1), r"credentials\.cert: .*clock"),
        "another user's": (
            lambda: creds.cert.write_bytes((tmp_path / "a" / "robots.pem").read_bytes()),
            now,
            r"credentials\.cert: expected the certificate of planner .*not of robots",
        ),
        "another CA's": (
            lambda: creds.root_ca.write_bytes((tmp_path / "b" / "ca.pem").read_bytes()),
            now,
            r"credentials\.root_ca: expected the CA that signed planner\.pem",
        ),
        "another key": (
            lambda: creds.key.write_bytes(other.credentials("planner").key.read_bytes()),
            now,
            r"credentials\.key: expected the private key of planner\.pem",
        ),
        "no key": (creds.key.unlink, now, r"credentials\.key: .*No such file"),
    }
    for what, (spoil, when, error) in cases.items():
        saved = {p: p.read_bytes() for p in (creds.cert, creds.key, creds.root_ca)}
        spoil()
        with pytest.raises(InvalidInput, match=error):
            security.check_bundle(creds, when)
        for p, data in saved.items():
            p.write_bytes(data)
        assert security.check_bundle(creds), what  # restored: accepted again


def test_a_certificate_due_for_renewal_is_flagged_30_days_ahead(tmp_path: Path) -> None:
    store, _ = security.ensure(tmp_path, users=USERS, router_hosts=HOSTS)
    end = security.check_bundle(store.credentials("planner"))
    assert not security.expiring_soon(end, end - dt.timedelta(days=31))
    assert security.expiring_soon(end, end - dt.timedelta(days=29))
