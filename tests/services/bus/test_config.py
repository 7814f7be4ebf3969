"""Bus configuration: TLS only with credentials, plain links on loopback only, secrets kept private."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from services.bus.config import BusConfig, Credentials, RouterAuth, client_config, router_config
from shared.errors import InvalidInput


def creds(tmp_path: Path, mode: int = 0o600) -> Path:
    path = tmp_path / "planner.json"
    doc = {"user": "planner", "password": "s3cret", "root_ca": "ca.pem", "cert": "planner.pem", "key": "planner.key"}
    path.write_text(json.dumps(doc))
    os.chmod(path, mode)
    return path


def test_credentials_resolve_paths_next_to_their_file_and_hide_the_password(tmp_path: Path) -> None:
    c = Credentials.load(creds(tmp_path))
    assert (c.user, c.root_ca, c.cert, c.key) == (
        "planner",
        tmp_path / "ca.pem",
        tmp_path / "planner.pem",
        tmp_path / "planner.key",
    )
    assert "s3cret" not in repr(c)
    assert Credentials.load(creds(tmp_path)) == c and json.loads(c.to_json(tmp_path))["root_ca"] == "ca.pem"


def test_a_credentials_file_others_may_read_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match="chmod 600"):
        Credentials.load(creds(tmp_path, 0o644))


@pytest.mark.parametrize("broken", [{"user": ""}, {"password": "a:b"}, {"cert": 3}])
def test_a_malformed_credentials_file_names_the_field(tmp_path: Path, broken: dict[str, object]) -> None:
    path = creds(tmp_path)
    path.write_text(json.dumps({**json.loads(path.read_text()), **broken}))
    with pytest.raises(InvalidInput, match=f"credentials.{next(iter(broken))}"):
        Credentials.load(path)


def test_with_credentials_every_link_is_mutual_tls_with_a_login(tmp_path: Path) -> None:
    c = Credentials.load(creds(tmp_path))
    cfg = client_config(7447, credentials=c)
    sec = cfg.security_json()
    assert cfg.connect == ("tls/127.0.0.1:7447",) and sec["transport/link/protocols"] == ["tls"]
    assert sec["transport/link/tls"]["enable_mtls"] is True and sec["transport/auth/usrpwd"]["user"] == "planner"
    assert "dictionary_file" not in sec["transport/auth/usrpwd"] and "access_control" not in sec
    with pytest.raises(InvalidInput, match="tls/ endpoint"):
        BusConfig(connect=("tcp/10.0.0.2:7447",), credentials=c)


def test_a_router_adds_its_logins_and_access_rules(tmp_path: Path) -> None:
    c = Credentials.load(creds(tmp_path))
    auth = RouterAuth(tmp_path / "passwords", json.dumps({"enabled": True, "default_permission": "deny"}))
    sec = router_config(7447, "site-a", credentials=c, auth=auth).security_json()
    assert sec["transport/auth/usrpwd"]["dictionary_file"] == str(tmp_path / "passwords")
    assert sec["transport/link/tls"]["listen_certificate"] == str(c.cert)
    assert sec["access_control"]["default_permission"] == "deny"
    with pytest.raises(InvalidInput, match="router_auth"):
        BusConfig(connect=("tls/127.0.0.1:7447",), credentials=c, router_auth=auth)  # a client


@pytest.mark.parametrize("endpoint", ["tcp/0.0.0.0:7447", "tcp/10.1.2.3:7447", "tls/127.0.0.1:7447"])
def test_without_credentials_only_plain_loopback_links_are_allowed(endpoint: str) -> None:
    assert BusConfig(connect=("tcp/127.0.0.1:7447",)).security_json() == {}
    with pytest.raises(InvalidInput, match="credentials"):
        BusConfig(connect=(endpoint,))
