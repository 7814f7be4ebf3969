"""The Grafana dashboard only queries metrics that the services define."""

import json
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_dashboard_metrics_exist_in_the_services() -> None:
    dash = json.loads((REPO / "deploy" / "grafana-dashboard.json").read_text())
    exprs = [t["expr"] for p in dash["panels"] for t in p["targets"]]
    used = {re.sub(r"_(total|bucket|count|sum)$", "", m) for e in exprs for m in re.findall(r"prefleet_[a-z_]+", e)}
    source = "\n".join(p.read_text() for p in (REPO / "services").rglob("*.py"))
    defined = set(re.findall(r'"(prefleet_[a-z_]+)"', source))
    assert used and used <= defined, used - defined
    assert len({p["id"] for p in dash["panels"]}) == len(dash["panels"])


def test_the_errors_panel_counts_errors_only() -> None:
    """It counted the gateway's redirects (307, `/` to `/ui/`) and 304s (the terminal's cached
    files) as errors: every page load lit up the panel."""
    dash = json.loads((REPO / "deploy" / "grafana-dashboard.json").read_text())
    (expr,) = [t["expr"] for p in dash["panels"] if p["title"] == "Errors by code" for t in p["targets"]]
    matchers = re.findall(r'outcome(!=|=|!~|=~)"([^"]*)"', expr)
    assert matchers

    def counted(outcome: str) -> bool:  # PromQL label matchers: regular expressions match whole values
        ops = {"=": lambda v: outcome == v, "!=": lambda v: outcome != v}
        ops |= {"=~": lambda v: re.fullmatch(v, outcome) is not None, "!~": lambda v: re.fullmatch(v, outcome) is None}
        return all(ops[op](value) for op, value in matchers)

    assert [o for o in ("ok", "200", "201", "204", "304", "307") if counted(o)] == []
    assert all(counted(o) for o in ("400", "401", "403", "404", "409", "413", "422", "500", "503", "not_found"))
    assert all(counted(o) for o in ("invalid_input", "unavailable", "internal", "conflict"))
