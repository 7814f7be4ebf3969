"""The alerting rules (deploy/prometheus-alerts.yml): well formed, on metrics the services define,
and firing when they should (Prometheus' own promtool runs tests/deploy/alerts_test.yml)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
RULES = REPO / "deploy" / "prometheus-alerts.yml"
CASES = Path(__file__).with_name("alerts_test.yml")
SEVERITIES = {"critical", "warning"}


def rules() -> list[dict[str, object]]:
    doc = yaml.safe_load(RULES.read_text())
    return [r for g in doc["groups"] for r in g["rules"]]


def promtool() -> str:
    beside = Path(sys.executable).with_name("promtool")  # where `./dev test` unpacks it
    found = str(beside) if beside.exists() else shutil.which("promtool")
    if found is None:
        if os.environ.get("PREFLEET_SKIP_PROMTOOL") == "1":
            pytest.skip("PREFLEET_SKIP_PROMTOOL=1")
        pytest.fail("promtool not found: `./dev test` unpacks it from Debian's prometheus package")
    return found


def test_every_alert_names_a_severity_a_summary_and_metrics_the_services_define() -> None:
    source = "\n".join(p.read_text() for p in (REPO / "services").rglob("*.py"))
    defined = set(re.findall(r'"(prefleet_[a-z_]+)"', source))
    names = [str(r["alert"]) for r in rules()]
    assert len(names) == len(set(names)) and names
    for r in rules():
        labels, notes = r["labels"], r["annotations"]
        assert isinstance(labels, dict) and labels["severity"] in SEVERITIES, r["alert"]
        assert isinstance(notes, dict) and notes["summary"] and notes["description"], r["alert"]
        used = {re.sub(r"_(total|bucket|count|sum)$", "", m) for m in re.findall(r"prefleet_[a-z_]+", str(r["expr"]))}
        assert used <= defined, (r["alert"], used - defined)


def test_every_alert_has_a_case_in_which_it_fires() -> None:
    cases = yaml.safe_load(CASES.read_text())
    fired = {c["alertname"] for t in cases["tests"] for c in t["alert_rule_test"] if c["exp_alerts"]}
    assert fired == {str(r["alert"]) for r in rules()}


def test_promtool_accepts_the_scrape_config_and_the_alerts_fire_when_they_should() -> None:
    tool = promtool()
    for argv in (["check", "config", str(REPO / "deploy" / "prometheus.yml")], ["test", "rules", str(CASES)]):
        done = subprocess.run([tool, *argv], capture_output=True, text=True, timeout=60, check=False)
        assert done.returncode == 0, done.stdout + done.stderr


def test_the_gateway_operations_the_alerts_name_are_its_routes() -> None:
    """The gateway labels a request ``<METHOD> <route path>``: a renamed route would leave an alert
    on a series that no longer exists, which never fires."""
    source = "\n".join(p.read_text() for p in (REPO / "services" / "gateway").glob("routes_*.py"))
    routes = set(re.findall(r'@router\.(get|post|put|delete|patch)\(\s*"([^"]+)"', source))
    named = {m for r in rules() for m in re.findall(r'op="([A-Z]+ [^"]+)"', str(r["expr"]))}
    assert named
    for op in named:
        method, path = op.split(" ", 1)
        assert (method.lower(), path) in routes, op
