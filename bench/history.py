"""History benchmark: what a year of learning sessions on one site costs the fleet.

Builds a data folder holding N learning sessions (N = 100, 1,000, 5,000 by default) and brings
the real fleet up on it (``prefleet up``: router, spec_store on SQLite, planner workers, learner,
gateway), then measures against N:

* spec_store's database size, and spec_store's own start (a process on the folder, until it answers);
* the fleet's start until it serves (the learner takes back every session at start) and the
  learner's resident memory then;
* ``GET /sessions`` (the terminal's Sessions view reads it) and ``GET /specs/{id}/versions``:
  latency and response size.

A fleet that does not come up (``prefleet up`` gives up on a service not serving within 60 s)
shows ``nan``.

The sessions are real: a few template sessions of ``--answers`` answers on the bundled warehouse
are run through the fleet over HTTP (one accepted, one closed, one left open), then spec_store's
own write code (:meth:`~services.spec_store.repository.SqliteRepository.append_event`,
``add_version``) logs N copies of them under new session ids: most closed, one in ten accepted
(each writing a spec version), one in twenty open. Each measure is printed with its ratio to the
smallest N's, measured in the same run. Run: ``./dev bench history [--sizes 100,1000,5000]``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import zenoh

sys.path.insert(0, str(Path(__file__).parent))
from e2e import MANAGER, OPERATOR, Fleet, ok, rss_bytes, tasks_between
from local_fleet import free_port

from services.bus.config import client_config, router_config
from services.launcher import spawn, stop, wait_alive
from services.spec_store.repository import DATABASE, SqliteRepository
from shared.contracts.base import decode, encode
from shared.contracts.log import SETTLED, AcceptedEvent, CreatedEvent, SettledEvent

SPEC = "warehouse"


def run_template(fleet: Fleet, pois: list[dict[str, Any]], answers: int, seed: int, end: str) -> str:
    """One session of ``answers`` answers (choices by a seeded simulated operator), then ``end``:
    accept, close or nothing (left open). Returns its id."""
    rng = np.random.default_rng(seed)
    body = {"spec_id": SPEC, "strategy": "deterministic", "tasks": tasks_between(pois, 6, rng), "budget": answers}
    view = ok(fleet.http.post("/sessions", json=body, headers=OPERATOR), 201)
    sid = str(view["session_id"])
    given = answers if end != "open" else answers // 2  # an open session is being answered
    while not view["done"] and view["pending"] is not None and view["iteration"] < given:
        q = view["pending"]
        choice = str(rng.choice(["a", "b", "same"]))
        view = ok(
            fleet.http.post(
                f"/sessions/{sid}/answers", json={"iteration": q["iteration"], "choice": choice}, headers=OPERATOR
            )
        )
    if end == "accept":
        ok(fleet.http.post(f"/sessions/{sid}/accept", json={}, headers=MANAGER), 201)
    elif end == "close":
        ok(fleet.http.post(f"/sessions/{sid}/close", json={"reason": "bench"}, headers=MANAGER))
    return sid


def templates(folder: Path, answers: int) -> dict[str, list[tuple[str, str, bytes]]]:
    """Run the template sessions through the fleet on ``folder``; their logs by how they ended."""
    fleet = Fleet(folder)
    try:
        spec = ok(fleet.http.get(f"/specs/{SPEC}", headers=OPERATOR))
        pois = ok(fleet.http.get(f"/maps/{spec['map_hash']}", headers=OPERATOR))["points_of_interest"]
        ids = {
            end: run_template(fleet, pois, answers, 11 + k, end) for k, end in enumerate(("accept", "close", "open"))
        }
    finally:
        fleet.stop()
    repo = SqliteRepository(folder / DATABASE)
    try:
        return {end: [(e.idem_key, e.kind, e.body) for e in repo.read_events(sid)] for end, sid in ids.items()}
    finally:
        repo.close()


def grow(folder: Path, logs: dict[str, list[tuple[str, str, bytes]]], upto: int, start: int) -> None:
    """Log copies of the templates as sessions ``start`` to ``upto - 1`` (one in ten accepted,
    each accept writing a spec version; one in twenty open; the others closed)."""
    repo = SqliteRepository(folder / DATABASE)
    try:
        for n in range(start, upto):
            end = "accept" if n % 10 == 0 else "open" if n % 20 == 1 else "close"
            sid, accepted = f"h{n:06d}", None
            for key, kind, template in logs[end]:
                body = template
                if kind == SETTLED:
                    summary = decode(template, SettledEvent).summary
                    update = {"session_id": sid, "accepted_version": accepted}
                    body = encode(SettledEvent(summary=summary.model_copy(update=update)))
                elif kind == "created":
                    body = encode(decode(template, CreatedEvent).model_copy(update={"session_id": sid}))
                elif kind == "accepted":
                    latest = repo.get_spec(SPEC)
                    version = repo.add_version(
                        SPEC,
                        base_version=latest.version,
                        geojson=latest.geojson,
                        author="bench",
                        message=f"revised by learning session {sid} after 20 answer(s)",
                        weights=latest.weights,
                    )
                    event, accepted = decode(template, AcceptedEvent), version.version
                    body = encode(event.model_copy(update={"version": version.version, "at": version.created_at}))
                repo.append_event(sid, key, kind, body)
    finally:
        repo.close()


def spec_store_start(folder: Path) -> float:
    """Seconds from spawning spec_store on ``folder`` until it answers on the bus."""
    port = free_port()
    site = "history"
    with (
        zenoh.open(router_config(port, site).zenoh_config()),
        zenoh.open(client_config(port, site, timeout_s=60).zenoh_config()) as session,
    ):
        bus = ["--site", site, "--connect", f"tcp/127.0.0.1:{port}", "--log-level", "WARNING"]
        t0 = time.perf_counter()
        proc = spawn("spec_store", ["spec-store", "--data-dir", str(folder), *bus], log_dir=folder / "bench-logs")
        try:
            wait_alive(session, site, "spec_store", "main", proc=proc, timeout=300)
            return time.perf_counter() - t0
        finally:
            stop([proc])


def timed(call: Callable[[], httpx.Response], repeat: int = 5) -> tuple[float, int, httpx.Response]:
    """Median seconds of ``repeat`` calls, the response's size in bytes, and the last response."""
    times, r = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = call()
        times.append(time.perf_counter() - t0)
        if r.status_code != 200:
            raise SystemExit(f"{r.request.method} {r.request.url}: {r.status_code} {r.text[:300]}")
    assert r is not None
    return statistics.median(times), len(r.content), r


def measure(folder: Path) -> dict[str, float]:
    out: dict[str, float] = {"db MiB": sum(p.stat().st_size for p in folder.glob(DATABASE + "*")) / 2**20}
    out["spec_store start s"] = spec_store_start(folder)
    t0 = time.perf_counter()
    try:
        fleet = Fleet(folder)
    except SystemExit as exc:  # prefleet up gave up: a service did not serve in time
        print(f"  the fleet did not come up: {exc}", flush=True)
        return {**out, "fleet up s": float("nan")}
    try:
        out["fleet up s"] = time.perf_counter() - t0
        learner = [pid for name, pid in fleet.processes() if name == "learner"]
        out["learner MiB"] = sum(rss_bytes(p) for p in learner) / 2**20
        s, size, r = timed(lambda: fleet.http.get("/sessions", headers=OPERATOR))
        out["GET /sessions ms"], out["GET /sessions KiB"] = s * 1000, size / 1024
        out["sessions listed"] = float(len(r.json()) if isinstance(r.json(), list) else len(r.json()["sessions"]))
        s, size, r = timed(lambda: fleet.http.get(f"/specs/{SPEC}/versions", headers=OPERATOR))
        out["GET versions ms"], out["GET versions KiB"] = s * 1000, size / 1024
        out["versions listed"] = float(len(r.json()) if isinstance(r.json(), list) else len(r.json()["versions"]))
        newest = f"/sessions/h{1:06d}"  # an open session: status served at once
        s, _, _ = timed(lambda: fleet.http.get(newest, headers=OPERATOR))
        out["GET open session ms"] = s * 1000
        s, _, _ = timed(lambda: fleet.http.get(f"/sessions/h{2:06d}", headers=OPERATOR), repeat=1)
        out["GET closed session ms (1st)"] = s * 1000
    finally:
        fleet.stop()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", default="100,1000,5000", help="comma-separated session counts, ascending")
    parser.add_argument("--answers", type=int, default=20, help="answers per session")
    parser.add_argument("--keep", type=Path, help="copy each data folder built here (NAME-N)")
    args = parser.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    rows: dict[int, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "data"
        t0 = time.perf_counter()
        logs = templates(folder, args.answers)
        print(f"template sessions run in {time.perf_counter() - t0:.0f} s", flush=True)
        done = 0
        for n in sizes:
            t0 = time.perf_counter()
            grow(folder, logs, n, done)
            done = n
            print(f"N = {n}: sessions logged in {time.perf_counter() - t0:.0f} s", flush=True)
            rows[n] = measure(folder)
            if args.keep is not None:
                shutil.copytree(folder, args.keep / f"history-{n}", dirs_exist_ok=True)
    names = list(dict.fromkeys(name for row in rows.values() for name in row))
    print(f"\n{'measure':30s}" + "".join(f"{'N=' + str(n):>12s}" for n in sizes) + f"{'ratio':>10s}")
    for name in names:
        values = [rows[n].get(name, float("nan")) for n in sizes]
        base = values[0] or 1e-9
        print(f"{name:30s}" + "".join(f"{v:12.1f}" for v in values) + f"{values[-1] / base:9.1f}x")
    print(f"(ratio: N={sizes[-1]} against N={sizes[0]} in this run; sessions x{sizes[-1] / sizes[0]:.0f})")


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    main()
