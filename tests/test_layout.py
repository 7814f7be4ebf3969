"""The layering of DESIGN.md, checked on the import graph of the source tree.

* The core (``shared/``) imports none of zenoh, HTTP, SQL or prometheus.
* A service does not import another service's internals: only the bus library
  (``services.bus``), the shared process helpers and the planner pool's client.
* Neither the gateway nor the learner can reach, even through other modules, the code that
  builds a motion graph or a feature matrix: planner workers are the only owners of graphs.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
IO_LIBRARIES = ("zenoh", "fastapi", "starlette", "uvicorn", "httpx", "http", "sqlite3", "prometheus_client")
SHARED_SERVICE_MODULES = {
    "services.bus",
    "services.logs",
    "services.metrics",
    "services.runtime",
    "services.planner.dispatcher",
}
GRAPH_BUILDERS = (
    "shared.lattice.build",
    "shared.rules.features",
    "shared.planning.dijkstra",
    "shared.sessions.local",
    "services.planner.cache",
    "services.planner.worker",
)


def module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for top in ("shared", "services") for p in (REPO / top).rglob("*.py")}


@cache
def imports_of(name: str) -> frozenset[str]:
    """Modules a module imports (absolute names; ``from a import b`` counts ``a`` and ``a.b``)."""
    path = modules()[name]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return frozenset(out)


def closure(name: str) -> set[str]:
    """Every project module reachable from ``name`` by imports."""
    known = modules()
    seen, todo = {name}, [name]
    while todo:
        for dep in imports_of(todo.pop()):
            if dep in known and dep not in seen:
                seen.add(dep)
                todo.append(dep)
    return seen


@pytest.mark.parametrize("name", sorted(n for n in modules() if n.startswith("shared")))
def test_the_core_imports_no_io_library(name: str) -> None:
    bad = {m for m in imports_of(name) if m.split(".")[0] in IO_LIBRARIES}
    assert not bad, f"{name} imports {sorted(bad)}"


@pytest.mark.parametrize("name", sorted(n for n in modules() if n.count(".") >= 2 and n.startswith("services.")))
def test_services_do_not_import_each_others_internals(name: str) -> None:
    own = ".".join(name.split(".")[:2])
    if own == "services.cli":  # the command line wires every service together
        return
    foreign = {
        m
        for m in imports_of(name)
        if m.startswith("services.")
        and not m.startswith(own)
        and not any(m == s or m.startswith(f"{s}.") for s in SHARED_SERVICE_MODULES)
        and ".".join(m.split(".")[:2]) in {".".join(k.split(".")[:2]) for k in modules()}
    }
    assert not foreign, f"{name} imports {sorted(foreign)}"


@pytest.mark.parametrize("name", sorted(n for n in modules() if n.startswith(("services.gateway", "services.learner"))))
def test_gateway_and_learner_cannot_reach_graph_builders(name: str) -> None:
    reached = closure(name) & set(GRAPH_BUILDERS)
    assert not reached, f"{name} reaches {sorted(reached)}"


def test_the_check_sees_the_planner_building_graphs() -> None:
    assert {"shared.lattice.build", "shared.rules.features"} <= closure("services.planner.main")
