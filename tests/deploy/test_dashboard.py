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
