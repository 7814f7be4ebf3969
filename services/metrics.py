"""Prometheus metrics shared by the services (request counts and latency by operation)."""

from __future__ import annotations

import errno
import socket

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, start_http_server

from shared.errors import InvalidInput

LATENCY_BUCKETS = (0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0)


class RequestMetrics:
    """``prefleet_requests_total{service, op, outcome}`` and ``prefleet_request_seconds{service, op}``."""

    def __init__(self, service: str, registry: CollectorRegistry) -> None:
        self.service = service
        self.registry = registry
        self.requests = Counter(
            "prefleet_requests",
            "Requests served, by operation and outcome",
            ["service", "op", "outcome"],
            registry=registry,
        )
        self.latency = Histogram(
            "prefleet_request_seconds",
            "Time to serve a request, by operation",
            ["service", "op"],
            buckets=LATENCY_BUCKETS,
            registry=registry,
        )

        self.queue_depth = Gauge(
            "prefleet_queue_depth", "Requests waiting for a worker thread", ["service"], registry=registry
        )
        self.set_queue_depth(0)  # served from the start: a service that has had no request yet has no queue

    def observe(self, op: str, outcome: str, seconds: float) -> None:
        self.requests.labels(self.service, op, outcome).inc()
        self.latency.labels(self.service, op).observe(seconds)

    def set_queue_depth(self, depth: int) -> None:
        self.queue_depth.labels(self.service).set(depth)


def serve_metrics(registry: CollectorRegistry, port: int, host: str = "127.0.0.1") -> None:
    """Expose ``/metrics`` on ``host:port`` (0 disables it); a port taken or an address this host
    does not have is refused naming ``--metrics-port`` or ``--metrics-host``."""
    if not port:
        return
    try:
        start_http_server(port, addr=host, registry=registry)
    except OSError as exc:
        if isinstance(exc, socket.gaierror) or exc.errno == errno.EADDRNOTAVAIL:
            raise InvalidInput("--metrics-host", f"an address of this host ({exc.strerror})", host) from None
        raise InvalidInput("--metrics-port", f"a free port on {host} ({exc.strerror})", port) from None
