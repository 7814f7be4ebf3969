"""What the Grafana dashboard and the alerting rules (deploy/) query, and scraping a fleet's metrics.

The dashboard's queries and the alerts' expressions name metrics and labels; :func:`missing` says which of them a scrape
of the running fleet does not have (a metric no endpoint serves, a label a ``by (...)`` or a
matcher uses that no series carries), and :func:`totals` adds up each metric's samples so a
test can see them move while the fleet works.
"""

from __future__ import annotations

import json
import re
from collections import defaultdict
from pathlib import Path

import httpx
import yaml
from prometheus_client.parser import text_string_to_metric_families

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"
DASHBOARD = DEPLOY / "grafana-dashboard.json"
ALERTS = DEPLOY / "prometheus-alerts.yml"
ADDED_BY_PROMETHEUS = {"instance", "job"}  # labels the scraper adds, not the services

Samples = dict[str, list[tuple[dict[str, str], float]]]


def expressions() -> list[str]:
    """The dashboard's queries and the alerting rules' expressions (PromQL)."""
    panels = json.loads(DASHBOARD.read_text())["panels"]
    alerts = [r for g in yaml.safe_load(ALERTS.read_text())["groups"] for r in g["rules"]]
    return [t["expr"] for p in panels for t in p["targets"]] + [str(r["expr"]) for r in alerts]


def queries() -> dict[str, set[str]]:
    """Every metric the dashboard and the alerts name, with the labels they group or match it by."""
    out: dict[str, set[str]] = defaultdict(set)
    for expr in expressions():
        grouped = {g.strip() for by in re.findall(r"by \(([^)]*)\)", expr) for g in by.split(",")}
        for name, matchers in re.findall(r"(prefleet_[a-z_]+)(\{[^}]*\})?", expr):
            out[name] |= grouped | set(re.findall(r"([a-z_]+)\s*[!=]~?", matchers))
    return dict(out)


def scrape(*urls: str) -> Samples:
    """The samples of every ``/metrics`` URL, by sample name."""
    out: Samples = defaultdict(list)
    for url in urls:
        for family in text_string_to_metric_families(httpx.get(url, timeout=10).text):
            for s in family.samples:
                out[s.name].append((dict(s.labels), float(s.value)))
    return dict(out)


def missing(samples: Samples) -> list[str]:
    """What the dashboard queries that the scrape does not have."""
    gaps = []
    for name, labels in sorted(queries().items()):
        series = samples.get(name, [])
        if not series:
            gaps.append(name)
        for label in sorted(labels - ADDED_BY_PROMETHEUS):
            if not any(label in s for s, _ in series):
                gaps.append(f"{name} by {label}")
    return gaps


def totals(samples: Samples) -> dict[str, float]:
    """Each metric the dashboard queries, its samples added up."""
    return {name: sum(v for _, v in samples.get(name, [])) for name in queries()}
