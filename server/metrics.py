"""Prometheus metrics of one gateway (its own registry, so several apps can live in one
process, as in the tests)."""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram


class Metrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter(
            "hyreach_http_requests",
            "HTTP requests",
            ["method", "route", "status"],
            registry=self.registry,
        )
        self.latency = Histogram(
            "hyreach_http_request_seconds",
            "HTTP request latency",
            ["method", "route"],
            buckets=(0.001, 0.0025, 0.005, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5, 1, 2.5),
            registry=self.registry,
        )
        self.jobs = Counter(
            "hyreach_jobs",
            "reach jobs that ended, by final state",
            ["state"],
            registry=self.registry,
        )
        self.submitted = Counter(
            "hyreach_jobs_submitted", "reach jobs accepted", registry=self.registry
        )
        self.running = Gauge(
            "hyreach_jobs_running", "reach jobs not yet ended", registry=self.registry
        )
        self.events = Counter(
            "hyreach_events", "job events published", ["type"], registry=self.registry
        )
        self.websockets = Gauge("hyreach_websockets", "open event streams", registry=self.registry)
        self.stage = Histogram(
            "hyreach_stage_seconds",
            "time spent per reach stage",
            ["stage"],
            buckets=(0.1, 0.5, 1, 2, 5, 10, 20, 40, 80, 160, 320),
            registry=self.registry,
        )
