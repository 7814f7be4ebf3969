"""Load benchmark: many operators at once, and a thousand robots told of a new version.

Brings up the whole fleet on loopback as a user does (``prefleet up``), then:

* **answers**: ``--sessions`` (40) learning sessions on the bundled warehouse, each answered as
  fast as possible by its own simulated operator (a thread with its own HTTP client and hidden
  weights); times each answer from its ``POST`` to its reply (which carries the next query), and
  counts errors. Meanwhile a reader polls ``GET /sessions/{id}/query`` round-robin: a read must
  not wait behind other sessions' answers. The baseline, measured first in the same run, is one
  session answered alone; the ratio printed is p99 under load over that p50. The headline is
  every answer; printed beside it, the answers sent while other sessions were still being
  created (all 40 start at once, and a creation plans about six times as many paths as an
  answer) and those sent after the last creation's reply. Also printed: the CPU seconds each
  fleet process used per answer (from /proc: less sensitive than wall-clock times to other work
  on the machine) and those of the bench's own simulated operators (they share the cores), both
  again from the last creation's reply on; and the mean latency Little's law gives for the
  throughput (sessions / answers per second: a closed loop of operators who answer at once, so
  no scheduling can make the mean answer faster than that).
* **fan-out**: ``--robots`` (1,000) robots assigned to warehouse tasks (``PUT
  /fleet/assignments``), one Zenoh subscriber each (the bench's own session, logged in as the
  bus administrator); then one new spec version is written. Each robot's delay is from the
  moment the learner published its path (``published_at`` of the robot notice) to the moment
  its subscriber had it; also the time from the version's write to the last robot served (this
  includes re-planning every robot). The baseline is the same for the 3 robots of ``prefleet up``.

Targets on 2 cores: answer p99 <= 1 s with 40 sessions; fan-out p99 <= 500 ms for 1,000 robots.
Run: ``./dev bench load`` (``--sessions``, ``--budget``, ``--robots`` to change the load).
"""

from __future__ import annotations

import argparse
import os
import ssl
import statistics
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import zenoh
from e2e import MANAGER, OPERATOR, Fleet, cost, hidden_weights, ok, tasks_between

from services.bus.config import Credentials, client_config
from shared import keys
from shared.contracts.base import decode
from shared.contracts.events import RobotNotice, RobotPathMsg

SITE = "default"
TLS = ssl.create_default_context()
"""One context for every client: httpx makes one per client otherwise, about 35 ms of CPU each,
which 40 operators would spend on the fleet's cores while their sessions are created."""


def admin_bus(fleet: Fleet) -> zenoh.Session:
    """A session of the bench on the fleet's bus, logged in as the administrator (may watch all)."""
    admin = Credentials.load(fleet.data / "secrets" / "admin.json")
    return zenoh.open(client_config(fleet.bus_port, SITE, credentials=admin).zenoh_config())


def pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def show(label: str, seconds: list[float], extra: str = "") -> None:
    ms = [s * 1000 for s in seconds]
    print(f"  {label:44s} n {len(ms):5d}  p50 {pct(ms, 50):8.1f} ms  p99 {pct(ms, 99):8.1f} ms{extra}")


class Timings:
    """What the operators measured: each answer's latency and when it was sent, each creation's
    latency and when its reply came (``time.perf_counter`` seconds)."""

    def __init__(self, sessions: int = 1) -> None:
        self.answers: list[float] = []
        self.sent: list[float] = []
        self.creations: list[float] = []
        self.created: list[float] = []
        self.sessions = sessions
        self.all_created = threading.Event()  # every session's creation has replied


def operator(url: str, body: dict[str, Any], seed: int, times: Timings, errors: list[str]) -> str | None:
    """Create one session and answer it to its end as fast as possible; the session id."""
    with httpx.Client(base_url=url, timeout=120, verify=TLS) as http:
        started = time.perf_counter()
        r = http.post("/sessions", json=body, headers=OPERATOR)
        times.created.append(time.perf_counter())
        times.creations.append(times.created[-1] - started)
        if len(times.created) >= times.sessions:
            times.all_created.set()
        if r.status_code != 201:
            errors.append(f"create {r.status_code}")
            return None
        view = r.json()
        w = hidden_weights(view["constraints"], np.random.default_rng(seed))
        while not view["done"] and view["pending"] is not None:
            q = view["pending"]
            ca, cb = cost(q["a"], w), cost(q["b"], w)
            choice = "same" if abs(ca - cb) < 1e-9 else ("a" if ca < cb else "b")
            started = time.perf_counter()
            try:
                r = http.post(
                    f"/sessions/{view['session_id']}/answers",
                    json={"iteration": q["iteration"], "choice": choice},
                    headers=OPERATOR,
                )
            except httpx.HTTPError as exc:
                errors.append(type(exc).__name__)
                return str(view["session_id"])
            times.answers.append(time.perf_counter() - started)
            times.sent.append(started)
            if r.status_code != 200:
                errors.append(f"answer {r.status_code}")
                return str(view["session_id"])
            view = r.json()
        return str(view["session_id"])


def answers(up: Fleet, n_sessions: int, budget: int, seed: int) -> None:
    url = f"http://127.0.0.1:{up.http_port}"
    http = httpx.Client(base_url=url, timeout=120, verify=TLS)
    spec = ok(http.get("/specs/warehouse", headers=OPERATOR))
    pois = ok(http.get(f"/maps/{spec['map_hash']}", headers=OPERATOR))["points_of_interest"]
    rng = np.random.default_rng(seed)

    def body(k: int) -> dict[str, Any]:
        return {"spec_id": "warehouse", "tasks": tasks_between(pois, 5, rng), "budget": budget, "seed": seed + k}

    solo = Timings()
    errors: list[str] = []
    operator(url, body(0), seed, solo, errors)
    alone = solo.answers
    print(f"answer POST -> reply with the next query (deterministic, warehouse, budget {budget}):")
    show("1 session alone (baseline)", alone)
    log = Timings(n_sessions)
    reads: list[float] = []
    ids: list[str] = []
    done = threading.Event()

    def reader() -> None:
        k = 0
        while not done.is_set():
            listed = [s["session_id"] for s in ok(http.get("/sessions", headers=OPERATOR))[1:]]
            if not listed:
                done.wait(0.05)
                continue
            sid = listed[k % len(listed)]
            k += 1
            started = time.perf_counter()
            r = http.get(f"/sessions/{sid}/query", headers=OPERATOR)
            reads.append(time.perf_counter() - started)
            if r.status_code != 200:
                errors.append(f"query {r.status_code}")

    bodies = [body(k) for k in range(1, n_sessions + 1)]
    threads = [
        threading.Thread(target=lambda b=b, k=k: ids.append(operator(url, b, seed + k, log, errors) or ""))
        for k, b in enumerate(bodies, 1)
    ]
    polling = threading.Thread(target=reader)
    steady: list[Any] = []  # answers, fleet CPU and the bench's CPU when the last creation replied

    def after_creations() -> None:
        if log.all_created.wait(600):
            steady.extend([len(log.answers), up.cpu_seconds(), time.process_time()])

    watcher = threading.Thread(target=after_creations, daemon=True)
    watcher.start()
    cpu_before = up.cpu_seconds()
    own_before = time.process_time()
    started = time.perf_counter()
    polling.start()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    done.set()
    polling.join()
    wall = time.perf_counter() - started
    own_after = time.process_time()
    own = own_after - own_before
    cpu_after = up.cpu_seconds()
    cpu = {k: v - cpu_before.get(k, 0.0) for k, v in cpu_after.items()}
    watcher.join(1.0)
    times = log.answers
    p99 = pct(times, 99)
    show(f"{n_sessions} sessions at once", times, f"  (target p99 <= 1000 ms) errors {len(errors)}")
    last = max(log.created, default=started)
    during = [t for t, at in zip(times, log.sent, strict=True) if at < last]
    show(f"  sent during the creations (first {last - started:.1f} s)", during)
    show("  sent after the last creation's reply", [t for t, at in zip(times, log.sent, strict=True) if at >= last])
    show(f"{n_sessions} creations: POST /sessions -> reply", log.creations)
    show("GET /sessions/{id}/query meanwhile", reads)
    rate = len(times) / wall
    print(f"  {len(times)} answers in {wall:.1f} s ({rate:.1f} answers/s); by Little's law", end=" ")
    print(f"{n_sessions} operators who answer at once wait about {n_sessions / rate:.2f} s", end=" ")
    print(f"for each (measured mean {statistics.fmean(times):.2f} s)")
    if errors:
        print("  errors: " + ", ".join(sorted(set(errors))))
    print(f"  p99 under load / p50 alone: {p99 / statistics.median(alone):.1f}x")
    per = ", ".join(f"{k} {1000 * v / len(times):.1f}" for k, v in sorted(cpu.items()) if v >= 0.005)
    print(f"  CPU per answer (ms, from /proc; sessions' creation included): {per};", end=" ")
    print(f"fleet {1000 * sum(cpu.values()) / len(times):.1f} (load average {os.getloadavg()[0]:.1f})")
    print(f"  the bench's {n_sessions} simulated operators and reader: {1000 * own / len(times):.1f} ms CPU per answer")
    if steady and len(times) > steady[0]:
        n_after = len(times) - steady[0]
        fleet = sum(v - steady[1].get(k, 0.0) for k, v in cpu_after.items())
        print(f"  after the last creation's reply ({n_after} answers):", end=" ")
        print(f"fleet {1000 * fleet / n_after:.1f} ms CPU per answer,", end=" ")
        print(f"the bench's operators {1000 * (own_after - steady[2]) / n_after:.1f}")


def fan_out(up: Fleet, n_robots: int, seed: int) -> None:
    http = up.http
    spec = ok(http.get("/specs/warehouse", headers=MANAGER))
    pois = ok(http.get(f"/maps/{spec['map_hash']}", headers=MANAGER))["points_of_interest"]
    rng = np.random.default_rng(seed)
    robots = [f"bench-{k}" for k in range(1, n_robots + 1)]
    tasks = tasks_between(pois, 2 * n_robots, rng)[:n_robots]
    assignments = [{"robot_id": r, "spec_id": "warehouse", "task": t} for r, t in zip(robots, tasks, strict=True)]
    received: list[tuple[float, bytes]] = []
    notices: list[bytes] = []
    enough, noticed = threading.Event(), threading.Event()  # every path / every notice received
    want = [0, 0, 0, 0]  # robots, spec version, paths and notices of that version received

    def on_path(sample: zenoh.Sample) -> None:
        at, raw = time.time(), sample.payload.to_bytes()
        received.append((at, raw))
        if decode(raw, RobotPathMsg).spec_version == want[1]:
            want[2] += 1
            if want[2] >= want[0]:
                enough.set()

    def on_notice(sample: zenoh.Sample) -> None:  # notices are for server push: they may be dropped
        raw = sample.payload.to_bytes()
        notices.append(raw)
        if decode(raw, RobotNotice).robot.spec_version == want[1]:
            want[3] += 1
            if want[3] >= want[0]:
                noticed.set()

    print(f"fan-out of a new spec version (one subscriber per robot, {n_robots} robots at most):")
    with admin_bus(up) as session:
        subs = [session.declare_subscriber(keys.robot_path(SITE, r), on_path) for r in robots]
        subs.append(session.declare_subscriber(keys.learner_events_all(SITE, "robot"), on_notice))
        base = float("nan")
        for count in (3, n_robots):
            ok(http.put("/fleet/assignments", json={"assignments": assignments[:count]}, headers=MANAGER))
            v = ok(http.get("/specs/warehouse", headers=MANAGER))
            # the version waited for first: a late path of the last round must not set ``enough``
            want[:] = [count, v["version"] + 1, 0, 0]
            received.clear()
            notices.clear()
            enough.clear()
            noticed.clear()
            written = time.time()
            body = {"base_version": v["version"], "geojson": v["geojson"], "message": "bench fan-out"}
            ok(http.post("/specs/warehouse/versions", json=body, headers=MANAGER), 201)
            enough.wait(120)
            served = time.time() - written
            noticed.wait(2.0)  # the last notices (each follows its path)
            published = {}
            for raw in list(notices):
                rec = decode(raw, RobotNotice).robot
                if rec.spec_version == v["version"] + 1:
                    published[rec.robot_id] = rec.published_at
            delays = []
            paths = 0
            for at, raw in list(received):
                msg = decode(raw, RobotPathMsg)
                if msg.spec_version == v["version"] + 1:
                    paths += 1
                    if msg.robot_id in published:
                        delays.append(at - published[msg.robot_id])
            label = f"{count} robots" + (" (baseline)" if count == 3 else "")
            target = "  (target p99 <= 500 ms)" if count > 3 else ""
            show(f"{label}: publication -> delivery", delays, f"{target}; {paths}/{count} paths delivered")
            print(f"  {label}: version written -> last robot served (re-planning included) {served:.2f} s")
            if count == 3:
                base = statistics.median(delays) if delays else float("nan")
        print(f"  p99 for {n_robots} robots / p50 for 3: {pct(delays, 99) / base:.1f}x")
        for s in subs:
            s.undeclare()  # type: ignore[no-untyped-call]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sessions", type=int, default=40)
    parser.add_argument("--budget", type=int, default=10, help="answers per session")
    parser.add_argument("--robots", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        up = Fleet(Path(tmp))
        try:
            print(f"fleet up in {time.perf_counter() - t0:.1f} s on {os.cpu_count()} cores")
            answers(up, args.sessions, args.budget, args.seed)
            fan_out(up, args.robots, args.seed)
        finally:
            up.stop()


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    main()
