"""A session's reported parameters are its strategy's parameters in the registry, with the session's values."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from shared.learning import registry
from shared.learning import session as ls
from shared.sessions.views import params_of, strategy_of
from tests.thesis_example import TASK


def config(
    strategy: str, *, subset: int = 5, p_hat: float = 0.85, cells_m: float | None = None, lam: float = 0.5
) -> ls.SessionConfig:
    cfg = ls.SessionConfig("s", "spec", 1, "h" * 64, (TASK,), {}, strategy, 7, 11, np.zeros(2), np.full(2, 8.0), 0.25)
    return replace(cfg, subset=subset, p_hat=p_hat, cells_m=cells_m, lam=lam)


@pytest.mark.parametrize("name", [n for n in registry.NAMES if n != "deterministic"] + ["deterministic:vertexSearch"])
def test_the_params_are_the_registrys_for_the_strategy(name: str) -> None:
    cfg = config(name, subset=3, p_hat=0.7, cells_m=0.5, lam=0.2)
    params = params_of(cfg)
    assert set(params) == {p.name for p in registry.info(strategy_of(cfg)).params}
    assert (params["budget"], params["seed"], params["publish"]) == (7, 11, cfg.publish)


def test_each_strategy_reports_its_own_values() -> None:
    assert params_of(config("deterministic:vertexSearch", subset=3)) == {
        "policy": "vertexSearch",
        "subset": 3,
        "eps": 0.25,
        "publish": "confirmed",
        "budget": 7,
        "seed": 11,
    }
    assert params_of(config("merr", p_hat=0.7))["p_hat"] == 0.7
    assert "p_hat" not in params_of(config("mvr", p_hat=0.7))  # its user model has no accuracy
    corr = params_of(config("corrections", cells_m=0.5, lam=0.2))
    assert (corr["cell_m"], corr["lam"]) == (0.5, 0.2)
    assert "eps" not in corr
