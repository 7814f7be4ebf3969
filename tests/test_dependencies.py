"""Every third-party package the code imports is declared in pyproject.toml.

The source (``shared/``, ``services/``) may import only ``[project] dependencies``; the tests and
benchmarks also the ``dev`` extra. A package that only arrives as another one's dependency (as
pydantic does with FastAPI) would go the day that one stops needing it.
"""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from importlib.metadata import packages_distributions
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
OWN = {"shared", "services", "tests", "bench"}


def declared(group: str | None) -> set[str]:
    project = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    specs = project["dependencies"] if group is None else project["optional-dependencies"][group]
    return {normalise(re.split(r"[<>=!~\[; ]", s, maxsplit=1)[0]) for s in specs}


def normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def imported(top: str) -> dict[str, str]:
    """Top-level modules imported by the files under ``top`` (``pytest.importorskip`` included), each
    with one file that imports it."""
    out: dict[str, str] = {}
    for path in sorted((REPO / top).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            elif _importorskip(node):
                names = [node.args[0].value]  # type: ignore[attr-defined]
            for name in names:
                out.setdefault(name.split(".")[0], str(path.relative_to(REPO)))
    return out


def _importorskip(node: ast.AST) -> bool:
    """``pytest.importorskip("x")``: a missing package would skip its tests, not fail them."""
    return (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Attribute)
        and node.func.attr == "importorskip"
        and bool(node.args)
        and isinstance(node.args[0], ast.Constant)
        and isinstance(node.args[0].value, str)
    )


def undeclared(tops: tuple[str, ...], allowed: set[str]) -> list[str]:
    dists = packages_distributions()
    bad = []
    for top in tops:
        for module, where in imported(top).items():
            local = (REPO / top / f"{module}.py").exists()  # a benchmark script's sibling module
            if module in OWN or local or module in sys.stdlib_module_names or module == "__future__":
                continue
            names = {normalise(d) for d in dists.get(module, [])}
            if not names & allowed:
                bad.append(f"{module} ({where}; distribution {', '.join(sorted(names)) or 'unknown'})")
    return sorted(bad)


def test_the_source_imports_only_declared_dependencies() -> None:
    assert undeclared(("shared", "services"), declared(None)) == []


@pytest.mark.parametrize("top", ["tests", "bench"])
def test_tests_and_benchmarks_import_only_declared_dependencies(top: str) -> None:
    assert undeclared((top,), declared(None) | declared("dev")) == []
