"""Certificates: issued by the CA, for the right names and uses, verifiable against it only."""

from __future__ import annotations

import datetime as dt

import pytest
from cryptography import x509
from cryptography.x509.oid import ExtendedKeyUsageOID

from services.bus import certs
from shared.errors import InvalidInput


@pytest.fixture(scope="module")
def ca() -> tuple[bytes, bytes]:
    return certs.new_ca("test CA", days=30)


def test_a_user_certificate_is_signed_by_its_ca_only(ca: tuple[bytes, bytes]) -> None:
    key, cert = certs.issue(*ca, "planner", days=10)
    other = certs.new_ca("other CA", days=30)
    assert certs.signed_by(cert, ca[1]) and not certs.signed_by(cert, other[1])
    assert certs.common_name(cert) == "planner" and certs.hosts_of(cert) == set()
    assert b"PRIVATE KEY" in key
    usages = x509.load_pem_x509_certificate(cert).extensions.get_extension_for_class(x509.ExtendedKeyUsage).value
    assert list(usages) == [ExtendedKeyUsageOID.CLIENT_AUTH]


def test_a_router_certificate_serves_its_hosts_and_authenticates_as_a_client(ca: tuple[bytes, bytes]) -> None:
    _, cert = certs.issue(*ca, "router", days=10, hosts=["127.0.0.1", "router.site-a"])
    assert certs.hosts_of(cert) == {"127.0.0.1", "router.site-a"}
    usages = x509.load_pem_x509_certificate(cert).extensions.get_extension_for_class(x509.ExtendedKeyUsage).value
    assert set(usages) == {ExtendedKeyUsageOID.CLIENT_AUTH, ExtendedKeyUsageOID.SERVER_AUTH}


def test_a_certificate_never_outlives_its_ca(ca: tuple[bytes, bytes]) -> None:
    _, cert = certs.issue(*ca, "learner", days=10_000)
    assert certs.expires(cert) == certs.expires(ca[1])
    _, short = certs.issue(*ca, "learner", days=3)
    left = certs.expires(short) - dt.datetime.now(dt.UTC)
    assert dt.timedelta(days=2) < left <= dt.timedelta(days=3)


def test_an_empty_name_is_refused(ca: tuple[bytes, bytes]) -> None:
    with pytest.raises(InvalidInput, match="common_name"):
        certs.issue(*ca, "", days=1)
