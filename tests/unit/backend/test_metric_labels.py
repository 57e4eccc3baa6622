"""The HTTP latency metric's label set stays bounded whatever methods and paths clients send."""

from __future__ import annotations

from typing import Any

from services.backend.config import BackendSettings
from services.backend.service import Backend
from shared.bus import BusSettings


def label_sets(backend: Backend) -> set[tuple[str, ...]]:
    return {
        (s.labels["method"], s.labels["route"], s.labels["status"])
        for family in backend.metrics.registry.collect()
        if family.name == "inus_backend_http_request_seconds"
        for s in family.samples
        if s.name.endswith("_count")
    }


def test_made_up_methods_and_paths_share_one_label_set() -> None:
    settings = BackendSettings(
        mongo_uri="mongodb://127.0.0.1:9", admin_password="labels-admin-password-4", mongo_timeout_ms=100
    )
    backend = Backend(settings, BusSettings(url="mqtt://127.0.0.1:9"))  # nothing connects: no route here needs it
    client: Any = backend.app.test_client()
    for i in range(50):
        assert client.open(f"/no/such/path/{i}", method=f"X{i}").status_code == 405
        assert client.open("/health", method=f"PROBE{i}").status_code == 405
    assert label_sets(backend) == {("other", "unmatched", "405")}
