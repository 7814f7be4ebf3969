"""Planner pool through a real router: store -> workers -> dispatcher, including a worker killed
mid-batch, and one killed and started again under its id."""

from __future__ import annotations

import os
import signal
import threading

import numpy as np
import pytest

from services.bus.rpc import call, call_raw
from services.planner.dispatcher import WorkerPool
from shared import keys
from shared.contracts import ops
from shared.contracts import planner as pl
from shared.contracts import store as st
from shared.contracts.base import decode, pack
from shared.errors import InvalidInput, NotFound
from shared.lattice import build_lattice
from shared.planning import InProcessPlanner
from shared.rules.features import feature_matrix
from shared.sites.warehouse import generate_warehouse
from tests.integration.conftest import SITE, SITE_CFG, Fleet, store_site


def costs(rows: object) -> np.ndarray:
    return np.array([[r.cost for r in row] for row in rows])  # type: ignore[attr-defined]


def load_site(fleet: Fleet) -> tuple[str, InProcessPlanner]:
    h, site = store_site(fleet)
    graph = build_lattice(site.grid)
    return h, InProcessPlanner(graph, feature_matrix(graph, site.spec))


def test_a_batch_through_the_pool_equals_in_process_planning(fleet: Fleet) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    fleet.planner("w2")
    h, local = load_site(fleet)
    site = generate_warehouse(SITE_CFG)
    rng = np.random.default_rng(0)
    f = local.features
    weights = np.vstack([f.initial_weights(), rng.uniform(f.lower, np.minimum(f.upper, 20), (5, f.dim))])
    with WorkerPool(fleet.session, SITE, timeout_s=60) as pool:
        assert pool.wait_for_workers(2) == ["w1", "w2"]
        planner = pool.planner("wh", 1)
        remote = planner.plan_batch(site.tasks, weights)
        table = planner.constraints()
    assert table.map_hash == h and [c.label for c in table.constraints] == [c.label for c in f.constraints]
    np.testing.assert_allclose([c.upper for c in table.constraints], f.upper)
    assert table.stats.states == local.graph.n_states and table.lattice.step_m == 0.5
    expected = local.plan_batch(site.tasks, weights)
    np.testing.assert_allclose(costs(remote), costs(expected), rtol=1e-9)
    assert [[r.task_id for r in row] for row in remote] == [[t.task_id for t in site.tasks]] * len(weights)


def test_killing_a_worker_mid_batch_still_completes_the_batch(fleet: Fleet) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    victim = fleet.planner("w2")
    _, local = load_site(fleet)
    site = generate_warehouse(SITE_CFG)
    f = local.features
    # enough plans that each worker's chunk takes a while: the victim dies with its chunk in flight
    weights = np.random.default_rng(1).uniform(f.lower, np.minimum(f.upper, 20), (240, f.dim))
    with WorkerPool(fleet.session, SITE, timeout_s=60) as pool:
        pool.wait_for_workers(2)
        planner = pool.planner("wh", 1)
        planner.plan_batch(site.tasks[:1], weights[:2])  # both workers have the graph cached now
        planner.plan_batch(site.tasks[:1], weights[2:4])
        out: dict[str, object] = {}

        def run() -> None:
            out["results"] = planner.plan_batch(site.tasks, weights)

        t = threading.Thread(target=run)
        t.start()
        assert pool.wait_busy("w2", timeout=30)
        os.kill(victim.popen.pid, signal.SIGKILL)
        t.join(timeout=120)
        assert not t.is_alive()
        assert pool.workers == ["w1"]
        assert pool.resent >= 1  # the victim had chunks in flight: they were re-sent to w1
    results = out["results"]
    expected = local.plan_batch(site.tasks, weights)
    np.testing.assert_allclose(costs(results), costs(expected), rtol=1e-9)


def test_a_worker_killed_mid_batch_and_started_again_under_its_id_answers_its_first_request(fleet: Fleet) -> None:
    fleet.spec_store()
    w1 = fleet.planner("w1")
    fleet.planner("w2")
    _, local = load_site(fleet)
    site = generate_warehouse(SITE_CFG)
    f = local.features
    weights = np.random.default_rng(2).uniform(f.lower, np.minimum(f.upper, 20), (240, f.dim))
    with WorkerPool(fleet.session, SITE, timeout_s=60) as pool:
        pool.wait_for_workers(2)
        planner = pool.planner("wh", 1)
        planner.plan_batch(site.tasks[:1], weights[:2])  # both workers have the graph cached now
        planner.plan_batch(site.tasks[:1], weights[2:4])
        out: dict[str, object] = {}
        t = threading.Thread(target=lambda: out.update(results=planner.plan_batch(site.tasks, weights)))
        t.start()
        assert pool.wait_busy("w1", timeout=30)
        fleet.kill(w1, "planner", "w1")  # with its chunks in flight
        fleet.planner("w1")  # the same id, an empty cache: its first request fetches from spec_store
        pool.wait_for_workers(2)
        get = pl.ConstraintsGet(spec=pl.SpecRef(spec_id="wh", spec_version=1))
        direct = call(fleet.session, keys.planner(SITE, "w1", "constraints"), ops.CONSTRAINTS, get, timeout=60)
        assert [c.label for c in direct.constraints] == [c.label for c in f.constraints]
        assert pool.planner("wh", 1).constraints() == direct  # through the pool, on whichever worker
        t.join(timeout=120)
        assert not t.is_alive() and pool.in_flight == 0  # no request of the dead w1 counts against the new one
    np.testing.assert_allclose(costs(out["results"]), costs(local.plan_batch(site.tasks, weights)), rtol=1e-9)


def test_garbled_messages_get_error_replies_and_services_keep_serving(fleet: Fleet) -> None:
    fleet.spec_store()
    fleet.planner("w1")
    for key, op in ((keys.store(SITE, "map/get"), ops.MAP_GET), (keys.planner(SITE, "w1", "plan"), ops.PLAN)):
        for garbage in (b"\xc1\xff", pack({"v": 7}), pack({"map_hash": 5})):
            with pytest.raises(InvalidInput):
                decode(call_raw(fleet.session, key, garbage, timeout=10), op.reply)
    bad_plan = pl.PlanBatch.model_construct(
        spec=pl.SpecRef(spec_id="nope", spec_version=1), tasks=[], weights=np.zeros((1, 1))
    )
    with pytest.raises(InvalidInput, match=r"tasks: expected at least 1 items"):
        call(fleet.session, keys.planner(SITE, "w1", "plan"), ops.PLAN, bad_plan, timeout=10)
    with pytest.raises(NotFound, match=r"^spec version 'nope@1' not found$") as missing:
        ref = pl.SpecRef(spec_id="nope", spec_version=1)
        call(
            fleet.session,
            keys.planner(SITE, "w1", "constraints"),
            ops.CONSTRAINTS,
            pl.ConstraintsGet(spec=ref),
            timeout=10,
        )
    assert (missing.value.kind, missing.value.key) == ("spec version", "nope@1")  # rebuilt, not re-worded
    h, _ = load_site(fleet)  # both still serve
    assert fleet.call()(ops.SPEC_GET, st.SpecGet(spec_id="wh")).map_hash == h


def test_services_serve_prometheus_metrics(fleet: Fleet) -> None:
    import httpx

    from tests.integration.conftest import free_port, wait_for

    store_port, learner_port = free_port(), free_port()
    # on another address than the default 127.0.0.1 (0.0.0.0 for a Prometheus on another host)
    metrics = ["--metrics-port", str(store_port), "--metrics-host", "127.0.0.2"]
    fleet.start("spec_store", ["spec-store", "--data-dir", str(fleet.tmp / "data"), *metrics], "spec_store", "main")
    with pytest.raises(httpx.ConnectError):
        httpx.get(f"http://127.0.0.1:{store_port}/metrics", timeout=5)
    fleet.planner("w1")
    fleet.learner(metrics_port=learner_port)
    load_site(fleet)
    with pytest.raises(NotFound):  # an error reply is counted too
        fleet.call()(ops.SPEC_GET, st.SpecGet(spec_id="missing"))

    def scrape(port: int, *lines: str) -> str | None:
        """The metrics once they show ``lines``: a request is counted just after its reply goes out,
        and the learner sees the planner's token a moment after it starts."""
        host = "127.0.0.2" if port == store_port else "127.0.0.1"
        text = httpx.get(f"http://{host}:{port}/metrics", timeout=5).text
        return text if all(line in text for line in lines) else None

    counted = 'prefleet_requests_total{op="spec/get",outcome="not_found",service="spec_store"} 1.0'
    text = wait_for(lambda: scrape(store_port, counted), 30, "the refused spec/get counted")
    assert 'prefleet_requests_total{op="map/put",outcome="ok",service="spec_store"} 1.0' in text
    assert "prefleet_request_seconds_bucket" in text and "prefleet_spec_versions_written_total 1.0" in text
    assert 'prefleet_queue_depth{service="spec_store"}' in text
    learner_text = wait_for(lambda: scrape(learner_port, "prefleet_planner_workers_live 1.0"), 30, "the learner's pool")
    assert "prefleet_learner_sessions_open 0.0" in learner_text
