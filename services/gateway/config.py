"""Gateway settings: the token file, validated once at start-up.

::

    {"mode": "production",
     "tokens": [{"name": "ann", "role": "fleet-manager", "token": "<at least 24 random characters>"},
                {"name": "olu", "role": "operator", "token": "..."}]}

Roles: ``admin``, ``fleet-manager``, ``operator``, ``viewer``. In production mode the gateway
refuses to start with no tokens, a token shorter than 24 characters, one of the
development tokens below, or a token file that others than its owner may read (as the bus
credentials files: ``chmod 600``).
"""

from __future__ import annotations

import hmac
import json
import stat
from dataclasses import dataclass
from pathlib import Path

from shared.errors import FormatError, InvalidInput
from shared.roles import ROLES

DEVELOPMENT_TOKENS = {
    "admin": "dev-admin-token",
    "fleet-manager": "dev-fleet-manager-token",
    "operator": "dev-operator-token",
    "viewer": "dev-viewer-token",
}
MIN_PRODUCTION_TOKEN = 24


@dataclass(frozen=True)
class Principal:
    name: str
    role: str


@dataclass(frozen=True)
class GatewayConfig:
    mode: str
    tokens: tuple[tuple[str, Principal], ...]

    def __post_init__(self) -> None:
        if self.mode not in ("development", "production"):
            raise InvalidInput("mode", "development or production", self.mode)
        for _, p in self.tokens:
            if p.role not in ROLES:
                raise InvalidInput("tokens.role", "one of " + ", ".join(ROLES), p.role)
        if self.mode == "production":
            if not self.tokens:
                raise InvalidInput("tokens", "at least one token in production mode")
            for secret, p in self.tokens:
                if secret in DEVELOPMENT_TOKENS.values():
                    raise InvalidInput("tokens.token", f"a secret of your own for {p.name}, not a development token")
                if len(secret) < MIN_PRODUCTION_TOKEN:
                    raise InvalidInput("tokens.token", f"at least {MIN_PRODUCTION_TOKEN} characters for {p.name}")
        secrets = [s for s, _ in self.tokens]
        if len(set(secrets)) != len(secrets):
            raise InvalidInput("tokens.token", "a different token for every principal")

    def lookup(self, token: str) -> Principal | None:
        """The principal of a token (compared in constant time)."""
        found = None
        for secret, p in self.tokens:
            if hmac.compare_digest(secret.encode(), token.encode()):
                found = p
        return found


def development_config() -> GatewayConfig:
    return GatewayConfig("development", tuple((t, Principal(f"dev-{r}", r)) for r, t in DEVELOPMENT_TOKENS.items()))


def load_config(path: Path | None) -> GatewayConfig:
    """Read the token file; without one, development mode with the development tokens."""
    if path is None:
        return development_config()
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(str(path), "file", "a readable JSON token file", str(exc)) from exc
    except json.JSONDecodeError as exc:
        raise FormatError(str(path), f"line {exc.lineno}", "valid JSON", exc.msg) from exc
    if not isinstance(doc, dict) or not isinstance(doc.get("tokens", []), list):
        raise FormatError(str(path), "tokens", "an object with a list of tokens")
    tokens = []
    for i, t in enumerate(doc.get("tokens", [])):
        if not isinstance(t, dict) or not all(isinstance(t.get(k), str) for k in ("name", "role", "token")):
            raise FormatError(str(path), f"tokens[{i}]", "an object with string name, role and token")
        tokens.append((t["token"], Principal(t["name"], t["role"])))
    try:
        config = GatewayConfig(str(doc.get("mode", "development")), tuple(tokens))
    except InvalidInput as exc:
        raise FormatError(str(path), exc.field or "document", exc.expected or "a valid value", exc.got) from exc
    mode = path.stat().st_mode
    if config.mode == "production" and mode & (stat.S_IRWXG | stat.S_IRWXO):
        expected = "a token file only its owner may read (chmod 600): it holds every bearer token"
        raise FormatError(str(path), "file", expected, oct(mode)[-3:])
    return config
