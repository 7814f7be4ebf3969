"""End-to-end benchmark: what an operator waits for, through the real fleet.

Brings up the whole fleet on loopback exactly as a user does (``prefleet up``: router, spec_store
on SQLite, two planner workers, learner, gateway, simulated robots), then over HTTP:

* imports the Nav2 depot (map, keep-out mask, speed mask, route graph: every rule) through
  ``POST /imports/nav2``;
* runs learning sessions answered by a simulated operator who holds hidden weights, on the
  bundled warehouse and on the depot, and times each answer from the ``POST`` until the next
  query is in hand (the answer's reply carries it);
* writes 10 versions of the warehouse specification, plans on each, and sums the resident
  memory of every fleet process.

Prints median and p95 per site and strategy, the fleet's memory, and last the ratio of the
thesis' 22 s per query (Table 4.3) to our median on the depot. Run: ``./dev bench e2e``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from services.gateway.config import DEVELOPMENT_TOKENS

REPO = Path(__file__).resolve().parents[1]
DEPOT = next(p for p in (REPO.parent / "shared" / "data" / "depot", REPO / "shared/sites/data/depot") if p.exists())
THESIS_SECONDS = 22.0
MANAGER = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['fleet-manager']}"}
OPERATOR = {"Authorization": f"Bearer {DEVELOPMENT_TOKENS['operator']}"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def rss_bytes(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    except OSError:
        return 0
    return 0


def tree(root: int) -> list[int]:
    """``root`` and every process below it (from /proc)."""
    children: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(d.name))
    out, todo = [], [root]
    while todo:
        pid = todo.pop()
        out.append(pid)
        todo.extend(children.get(pid, []))
    return out


class Fleet:
    """``prefleet up`` in a temporary folder, on free ports."""

    def __init__(self, data: Path) -> None:
        self.http_port, self.bus_port, self.data = free_port(), free_port(), data
        argv = ["up", "--port", str(self.bus_port), "--http-port", str(self.http_port), "--metrics-base", "0"]
        argv += ["--data-dir", str(data), "--log-level", "WARNING"]
        self.proc = subprocess.Popen([sys.executable, "-m", "services.cli", *argv], stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            if line.startswith("Ctrl-C stops everything"):
                break
        else:
            raise SystemExit(f"prefleet up exited with {self.proc.wait()}")
        self.http = httpx.Client(base_url=f"http://127.0.0.1:{self.http_port}", timeout=300)

    def processes(self) -> list[tuple[str, int]]:
        """(prefleet command, pid) of every fleet process; a planner is named with its id."""
        out = []
        for pid in tree(self.proc.pid):
            try:
                argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            words = [a.decode() for a in argv if a]
            if not words:
                continue
            name = words[words.index("services.cli") + 1] if "services.cli" in words else Path(words[0]).name
            if name == "planner" and "--id" in words:
                name = f"planner {words[words.index('--id') + 1]}"
            out.append((name, pid))
        return out

    def memory(self) -> dict[str, int]:
        """Resident bytes of each fleet process, by its prefleet command."""
        out: dict[str, int] = {}
        for name, pid in self.processes():
            out[name] = out.get(name, 0) + rss_bytes(pid)
        return out

    def cpu_seconds(self) -> dict[str, float]:
        """CPU seconds (user + system) each fleet process has used, by its prefleet command."""
        out: dict[str, float] = {}
        for name, pid in self.processes():
            try:
                fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            out[name] = out.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        return out

    def stop(self) -> None:
        self.proc.send_signal(signal.SIGTERM)
        self.proc.wait(timeout=30)


def ok(r: httpx.Response, status: int = 200) -> Any:
    if r.status_code != status:
        raise SystemExit(f"{r.request.method} {r.request.url}: {r.status_code} {r.text[:500]}")
    return r.json()


def hidden_weights(constraints: list[dict[str, Any]], rng: np.random.Generator) -> np.ndarray:
    """An operator's own weights inside the bounds: penalties up to 15 s per unit, lanes worth 50-100 %
    of their largest reward."""
    signs = np.array([c["sign"] for c in constraints])
    lower = np.array([c["lower"] for c in constraints])
    upper = np.array([c["upper"] for c in constraints])
    return np.where(signs > 0, rng.uniform(0, np.minimum(15.0, upper)), rng.uniform(0.5, 1.0, signs.size) * lower)


def cost(path: dict[str, Any], w: np.ndarray) -> float:
    return float(path["travel_time"] + np.dot(path["phi"], w))


def run_session(fleet: Fleet, body: dict[str, Any], seed: int) -> list[float]:
    """One session answered as fast as possible; seconds from each answer's POST to its reply."""
    view = ok(fleet.http.post("/sessions", json=body, headers=OPERATOR), 201)
    w = hidden_weights(view["constraints"], np.random.default_rng(seed))
    times = []
    while not view["done"] and view["pending"] is not None:
        q = view["pending"]
        ca, cb = cost(q["a"], w), cost(q["b"], w)
        choice = "same" if abs(ca - cb) < 1e-9 else ("a" if ca < cb else "b")
        started = time.perf_counter()
        view = ok(
            fleet.http.post(
                f"/sessions/{view['session_id']}/answers",
                json={"iteration": q["iteration"], "choice": choice},
                headers=OPERATOR,
            )
        )
        times.append(time.perf_counter() - started)
    return times


def tasks_between(
    pois: list[dict[str, Any]], n: int, rng: np.random.Generator, apart_m: float = 2.0
) -> list[dict[str, str]]:
    """Up to ``n`` tasks between random points of interest at least ``apart_m`` apart (two route
    nodes of a Nav2 graph can sit so close that both snap to the same lattice state)."""
    picks = rng.choice(len(pois), size=(n, 2), replace=True)
    return [
        {"from": pois[a]["name"], "to": pois[b]["name"]}
        for a, b in picks
        if np.hypot(pois[a]["x"] - pois[b]["x"], pois[a]["y"] - pois[b]["y"]) >= apart_m
    ]


def import_depot(fleet: Fleet) -> dict[str, Any]:
    files = [
        (group, (name, (DEPOT / name).read_bytes()))
        for group, names in (
            ("map", ("depot.yaml", "depot.pgm")),
            ("keepout", ("depot_keepout.yaml", "depot_keepout.pgm")),
            ("speed", ("depot_speed.yaml", "depot_speed.pgm")),
            ("graph", ("depot_graph.geojson",)),
        )
        for name in names
    ]
    return dict(ok(fleet.http.post("/imports/nav2", files=files, data={"spec_id": "depot"}, headers=MANAGER), 201))


def line(label: str, times: list[float], target: float | None = None) -> float:
    med = statistics.median(times)
    p95 = float(np.percentile(times, 95))
    goal = f" (target median <= {target * 1000:.0f} ms)" if target else ""
    print(f"  {label:36s} answers {len(times):3d}  median {med * 1000:7.1f} ms  p95 {p95 * 1000:7.1f} ms{goal}")
    return med


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--budget", type=int, default=15, help="answers per session")
    parser.add_argument("--sessions", type=int, default=2, help="sessions per site and strategy")
    parser.add_argument("--strategies", default="deterministic,merr", help="comma-separated strategies")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        fleet = Fleet(Path(tmp))
        try:
            print(f"fleet up in {time.perf_counter() - t0:.1f} s; depot from {DEPOT}")
            depot = import_depot(fleet)
            constraints = ok(fleet.http.get("/specs/depot/versions/1/constraints", headers=OPERATOR))
            print(
                f"depot: {depot['rules']} rules, {len(constraints['constraints'])} constraints, "
                f"{constraints['stats']['states']} lattice states"
            )
            sites = {
                "warehouse": ok(fleet.http.get("/specs/warehouse", headers=OPERATOR)),
                "depot": depot["spec"],
            }
            medians: dict[str, float] = {}
            print("answer POST -> next query in hand:")
            for site, spec in sites.items():
                pois = ok(fleet.http.get(f"/maps/{spec['map_hash']}", headers=OPERATOR))["points_of_interest"]
                for strategy in args.strategies.split(","):
                    times: list[float] = []
                    for k in range(args.sessions):
                        body = {
                            "spec_id": spec["spec_id"],
                            "strategy": strategy,
                            "tasks": tasks_between(pois, 6, rng),
                            "budget": args.budget,
                            "seed": args.seed + k,
                        }
                        times += run_session(fleet, body, args.seed + 100 + k)
                    target = 0.150 if site == "warehouse" else None
                    medians[f"{site}/{strategy}"] = line(f"{site} ({strategy})", times, target)
            spec = sites["warehouse"]
            geo = spec["geojson"]
            version = spec["version"]
            task = tasks_between(
                ok(fleet.http.get(f"/maps/{spec['map_hash']}", headers=OPERATOR))["points_of_interest"], 2, rng
            )
            for k in range(10):  # ten versions, each planned on: every worker that serves it caches it
                moved = json.loads(json.dumps(geo))
                moved["features"] = moved["features"][: len(moved["features"]) - (k % 3)]
                body = {"base_version": version, "geojson": moved, "message": f"bench version {k + 1}"}
                version = ok(fleet.http.post("/specs/warehouse/versions", json=body, headers=MANAGER), 201)["version"]
                ok(fleet.http.post("/plan", json={"spec_id": "warehouse", "tasks": task}, headers=OPERATOR))
            parts = fleet.memory()
            mib = sum(parts.values()) / 2**20
            print(f"fleet resident memory after 10 more spec versions: {mib:.0f} MiB (target <= 1536 MiB)")
            print("  " + ", ".join(f"{k} {v / 2**20:.0f}" for k, v in sorted(parts.items())) + " (MiB)")
        finally:
            fleet.stop()
    depot_median = medians.get("depot/deterministic") or min(v for k, v in medians.items() if k.startswith("depot/"))
    print(f"thesis 22 s per query / our depot median: {THESIS_SECONDS / depot_median:.0f}x")


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    main()
