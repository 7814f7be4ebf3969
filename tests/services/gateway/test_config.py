"""The gateway's token file: what production mode refuses before anything starts."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from services.gateway.config import load_config
from shared.errors import FormatError

TOKENS = [{"name": "ann", "role": "fleet-manager", "token": "k3Yb0Jq9mXw2Lr7Tz5Vn8Pc4"}]


def token_file(tmp_path: Path, mode: int, doc_mode: str = "production") -> Path:
    path = tmp_path / "tokens.json"
    path.write_text(json.dumps({"mode": doc_mode, "tokens": TOKENS}))
    path.chmod(mode)
    return path


@pytest.mark.parametrize("mode", [0o644, 0o640, 0o604, 0o660], ids=oct)
def test_a_production_token_file_others_may_read_is_refused(tmp_path: Path, mode: int) -> None:
    with pytest.raises(FormatError) as err:
        load_config(token_file(tmp_path, mode))
    assert err.value.field == f"{tmp_path / 'tokens.json'}:file"
    assert "chmod 600" in err.value.message and oct(mode)[-3:] in err.value.message


def test_a_production_token_file_of_its_owner_only_is_loaded(tmp_path: Path) -> None:
    config = load_config(token_file(tmp_path, 0o600))
    assert config.mode == "production"
    principal = config.lookup(TOKENS[0]["token"])
    assert principal is not None and (principal.name, principal.role) == ("ann", "fleet-manager")
    assert load_config(token_file(tmp_path, 0o644, "development")).mode == "development"  # development: as it is
