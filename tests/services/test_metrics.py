"""The metrics every service serves: present from the start, so a dashboard reads 0, not no data."""

from __future__ import annotations

from prometheus_client import CollectorRegistry

from services.metrics import RequestMetrics


def test_a_service_serves_its_queue_depth_before_its_first_request() -> None:
    """A planner worker that had served nothing yet served no queue-depth sample, so the
    dashboard's panel had a hole for it and a scrape of its port lacked the metric."""
    registry = CollectorRegistry()
    metrics = RequestMetrics("planner", registry)
    assert registry.get_sample_value("prefleet_queue_depth", {"service": "planner"}) == 0.0
    metrics.set_queue_depth(3)
    assert registry.get_sample_value("prefleet_queue_depth", {"service": "planner"}) == 3.0
