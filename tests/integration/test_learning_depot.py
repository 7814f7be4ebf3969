"""Learning on a real site over HTTP: the Nav2 depot with all its rules, every strategy that learns rule weights.

The depot is imported through ``POST /imports/nav2`` (keep-out and speed masks, route graph:
67 rules, 184 constraints, violations in seconds). For each strategy one session of six tasks
between route nodes is answered by a simulated operator who holds hidden weights in seconds per
second of violation (penalties log-uniform over 0.03-30, lane rewards up to their bound) and
never errs (so answers count at once: nothing to confirm). Within 20 answers, every strategy's
accepted specification must make the tasks cheaper for the operator than the initial paths, which
obey every rule, by at least 5 % and by 8 % on average over the strategies; and it must narrow the
interval (or posterior) of rules on the tasks' corridors (the penalties the tasks' fastest paths
break): at least half of them for the strategies with a posterior (MERR, regret, MVR, information
gain; the sampled ones draw penalties log-uniform under the site prior, as the pools are drawn),
at least one for the deterministic strategy and the random baseline. On the depot every
alternative path also changes which of its 39 two-way roads it follows, and a lane's reward can
make a detour along it nearly free, so an answer that keeps a rule rarely bounds its penalty in
the feasible set, and when it does it raises the bottom of an interval whose top is the clip (a
rule's interval narrows when its width falls by 1 % or its bottom rises by 1 ms per unit); random
weights break several rules at once and bound only their sum.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import httpx
import numpy as np
import pytest

from services.gateway.config import DEVELOPMENT_TOKENS
from shared.learning.registry import RULE_LEARNERS
from tests.integration.conftest import open_fleet
from tests.integration.test_imports import depot_files

MANAGER = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['fleet-manager']}"}
OPERATOR = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['admin']}"}  # starts and answers sessions


@pytest.fixture(scope="module")
def depot(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[httpx.Client, dict[str, Any]]]:
    with open_fleet(tmp_path_factory.mktemp("depot")) as fleet:
        fleet.spec_store()
        fleet.planner("w1")
        fleet.planner("w2")
        fleet.learner()
        c = httpx.Client(base_url=fleet.gateway(), timeout=300)
        files = depot_files("map", "keepout", "speed", "graph")
        r = c.post("/imports/nav2", files=files, data={"spec_id": "depot"}, headers=MANAGER)
        assert r.status_code == 201, r.text
        yield c, r.json()


def ok(r: httpx.Response, status: int = 200) -> Any:
    assert r.status_code == status, r.text
    return r.json()


def cost(path: dict[str, Any], w: np.ndarray) -> float:
    return float(path["travel_time"] + np.dot(path["phi"], w))


GAINS: dict[str, float] = {}
POSTERIORS = ("merr", "regret", "regret-incremental", "mvr", "entropy")


@pytest.mark.parametrize("strategy", RULE_LEARNERS)  # corrections: tests/integration/test_unified_sessions.py
def test_every_strategy_learns_the_corridors_rules_and_the_accepted_paths_are_cheaper(
    depot: tuple[httpx.Client, dict[str, Any]], strategy: str
) -> None:
    c, imported = depot
    rng = np.random.default_rng(sum(map(ord, strategy)))
    pois = [p["name"] for p in imported["map"]["points_of_interest"]]
    picks = rng.choice(len(pois), size=(6, 2), replace=False)
    tasks = [{"from": pois[a], "to": pois[b]} for a, b in picks]
    body = {"spec_id": "depot", "strategy": strategy, "tasks": tasks, "budget": 20, "seed": 5, "publish": "at once"}
    view = ok(c.post("/sessions", json=body, headers=OPERATOR), 201)
    sid, table = view["session_id"], view["constraints"]
    signs = np.array([k["sign"] for k in table])
    lower = np.array([k["lower"] for k in table])
    w = np.where(signs > 0, 10 ** rng.uniform(-1.5, 1.5, signs.size), rng.uniform(0.0, 1.0, signs.size) * lower)
    before = ok(c.get(f"/sessions/{sid}/revised-spec", headers=OPERATOR))["constraints"]
    while not view["done"] and view["pending"] is not None:
        q = view["pending"]
        ca, cb = cost(q["a"], w), cost(q["b"], w)
        choice = "same" if abs(ca - cb) < 1e-9 else ("a" if ca < cb else "b")
        view = ok(
            c.post(f"/sessions/{sid}/answers", json={"iteration": q["iteration"], "choice": choice}, headers=OPERATOR)
        )
    assert view["iteration"] <= 21  # 20 queries, and a doubtful last answer asked once more
    after = ok(c.get(f"/sessions/{sid}/revised-spec", headers=OPERATOR))

    def plan(weights: list[float]) -> list[dict[str, Any]]:
        reply = ok(
            c.post(
                "/plan", json={"spec_id": "depot", "version": 1, "tasks": tasks, "weights": weights}, headers=OPERATOR
            )
        )
        return list(reply["paths"])

    fastest = plan([0.0] * len(table))
    corridor = {table[i]["rule_id"] for p in fastest for i in np.nonzero(np.array(p["phi"]) > 0)[0] if signs[i] > 0}

    def narrowed(b: dict[str, Any], a: dict[str, Any]) -> bool:
        if b["interval"] and a["interval"]:
            (lo0, hi0), (lo1, hi1) = b["interval"], a["interval"]
            # a bottom that rose by a millisecond per unit counts: an interval's top at the clip means
            # "at least its bottom", so a kept rule's new bottom is a small share of its width
            if hi1 - lo1 < 0.99 * (hi0 - lo0) or lo1 - lo0 >= 1e-3:
                return True
        return bool(
            b["posterior_std"] and a["posterior_std"] is not None and a["posterior_std"] < 0.9 * b["posterior_std"]
        )

    learned = {a["rule_id"] for b, a in zip(before, after["constraints"], strict=True) if narrowed(b, a)}
    share = len(learned & corridor) / len(corridor)
    initial, accepted = plan([k["initial"] for k in table]), plan(after["weights"])
    gain = float(np.mean([1 - cost(x, w) / cost(y, w) for x, y in zip(accepted, initial, strict=True)]))
    GAINS[strategy] = gain
    assert share >= (0.5 if strategy in POSTERIORS else 1 / len(corridor)), (strategy, sorted(corridor - learned))
    assert gain >= 0.05, (strategy, gain)


def test_the_accepted_specifications_save_eight_percent_on_average() -> None:
    assert set(GAINS) == set(RULE_LEARNERS), "runs after the sessions above"
    assert sum(GAINS.values()) / len(GAINS) >= 0.08, GAINS
