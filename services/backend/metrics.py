"""Prometheus metrics of one back end: ingest counts and lag, HTTP latency, live-stream clients."""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator
from typing import Any

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily, Metric
from prometheus_client.registry import Collector
from pymongo.errors import PyMongoError

logger = logging.getLogger(__name__)

_LAG_BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 300)
_HTTP_BUCKETS = (0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 10)


class Metrics:
    """The metric objects, registered in a registry of their own (one per application)."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        r = self.registry
        self.ingested = Counter(
            "inus_backend_messages_ingested", "Messages stored, per topic kind", ["kind"], registry=r
        )
        self.rejected = Counter(
            "inus_backend_messages_rejected",
            "Messages refused, per topic kind and reason",
            ["kind", "reason"],
            registry=r,
        )
        self.dead_letters = Counter(
            "inus_backend_dead_letters", "Dead letters published by services, per service", ["service"], registry=r
        )
        self.lag = Histogram(
            "inus_backend_ingest_lag_seconds",
            "From a message's timestamp to its storage",
            buckets=_LAG_BUCKETS,
            registry=r,
        )
        self.batch_size = Histogram(
            "inus_backend_ingest_batch_messages",
            "Messages per stored batch",
            buckets=(1, 10, 50, 100, 250, 500, 1000, 2500, 5000),
            registry=r,
        )
        self.pending = Gauge("inus_backend_ingest_pending", "Messages received but not yet stored", registry=r)
        self.store_retries = Counter("inus_backend_store_retries", "Batch writes retried (database down)", registry=r)
        self.http = Histogram(
            "inus_backend_http_request_seconds",
            "HTTP request latency, per method, route and status",
            ["method", "route", "status"],
            buckets=_HTTP_BUCKETS,
            registry=r,
        )
        self.stream_clients = Gauge("inus_backend_stream_clients", "Connected live-stream clients", registry=r)
        self.commands = Counter("inus_backend_commands", "Commands issued, per kind", ["kind"], registry=r)
        self.untracked_fixes = Gauge(
            "inus_backend_untracked_fixes", "Fixes of no confirmed track, left out of the objects", registry=r
        )
        self.alerts_grouped = Gauge(
            "inus_backend_alerts_grouped", "Alerts held back by a rule's rate limit and grouped", registry=r
        )
        self.repeated_fixes = Gauge(
            "inus_backend_repeated_fixes", "Fixes delivered again that their object had absorbed already", registry=r
        )
        self.partitions_held = Gauge(
            "inus_backend_lifecycle_partitions_held", "Lifecycle partitions this instance holds", registry=r
        )
        self.bus_commands = Counter(
            "inus_backend_bus_commands",
            "Commands seen on the bus, per kind and whether the audit trail holds them (no: not sent by a back end)",
            ["kind", "audited"],
            registry=r,
        )


class ServiceStatusCollector(Collector):
    """The services' own counters at scrape time, from their latest status messages in the store (so every back
    end instance reports every service, whichever instance stored the status)."""

    def __init__(self, load: Callable[[], list[dict[str, Any]]]) -> None:
        self._load = load

    def collect(self) -> Iterator[Metric]:
        """Dropped as stale and handled (counters since the service started), and lag (gauge), per instance."""
        labels = ["service", "instance"]
        dropped = CounterMetricFamily(
            "inus_service_dropped_stale", "Messages a service dropped as older than its staleness budget", labels=labels
        )
        processed = CounterMetricFamily(
            "inus_service_processed", "Messages a service handled within its staleness budget", labels=labels
        )
        lag = GaugeMetricFamily(
            "inus_service_lag_seconds", "Capture-to-handling lag of the last message a service handled", labels=labels
        )
        try:
            docs = self._load()
        except PyMongoError as exc:
            logger.warning("service statuses not read for /metrics: %s", exc)
            docs = []
        for doc in docs:
            names = [doc["service"], doc["instance"]]
            dropped.add_metric(names, doc["dropped_stale"])
            processed.add_metric(names, doc["processed"])
            if doc.get("lag_s") is not None:
                lag.add_metric(names, doc["lag_s"])
        yield from (dropped, processed, lag)
