"""Event pipeline benchmark: detections/s absorbed into object events, and alert latency to a live-stream client.

Starts its own Mosquitto (development config) and nx-27017 (or uses ``MONGO_URI``) and a back end with its
HTTP server:

    .venv/bin/python bench/events.py [--detections 20000] [--objects 100] [--alerts 50] [--quick]

``detections_per_s``: localized fixes of ``--objects`` multi-object tracks (source ``detection`` with the
track id, as localization sends tracked detections; 5 frames/s each) published with QoS 1 by another client,
divided by the time until the back end has stored every fix and its lifecycle has absorbed them all.
``engine_detections_per_s``: the lifecycle alone, in process (observe + take, one zone).
``ingest_only_detections_per_s``: the same fixes into a back end without the lifecycle (same run, same servers);
``lifecycle_ratio`` compares the two.
``alert_latency_p95_ms``: a fix stamped with the wall clock as its capture time, for a new person inside a zone,
until the alert arrives on ``GET /api/v1/stream?channels=alerts`` (broker, ingest batch, store, live stream;
detection and localization time are not included).
"""

from __future__ import annotations

import argparse
import http.client
import importlib.util
import json
import logging
import queue
import statistics
import sys
import tempfile
import threading
import time
import uuid
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.support.servers import servers  # noqa: E402
from services.backend.config import BackendSettings  # noqa: E402
from services.backend.lifecycle.engine import Lifecycle, LifecycleSettings  # noqa: E402
from services.backend.lifecycle.rules import ZoneRule  # noqa: E402
from services.backend.server import HttpServer  # noqa: E402
from services.backend.service import Backend  # noqa: E402
from shared.bus import Bus, BusSettings  # noqa: E402
from shared.contracts import topics  # noqa: E402
from shared.contracts.common import BBox, GeoPosition, ObjectClass, UtmPosition  # noqa: E402
from shared.contracts.events import Severity  # noqa: E402
from shared.contracts.localization import FixSource, LocalizedObject, Uncertainty  # noqa: E402

PASSWORD = "bench-events-admin-7"
LAT0, LON0 = 37.9400, 23.6400
RING = [[23.6410, 37.9390], [23.6430, 37.9390], [23.6430, 37.9410], [23.6410, 37.9410], [23.6410, 37.9390]]
T0 = datetime(2026, 3, 1, 10, 0, 0, tzinfo=UTC)
KEYS = (
    "detections_per_s",
    "engine_detections_per_s",
    "ingest_only_detections_per_s",
    "lifecycle_ratio",
    "object_events",
    "alert_latency_p50_ms",
    "alert_latency_p95_ms",
    "detections",
    "objects",
    "alerts",
    "database",
    "http_server",
    "quick",
)
"""The keys of the JSON object this bench prints."""


def fix(obj: int, frame: int, *, capture: datetime | None = None, lon: float | None = None) -> LocalizedObject:
    """A multi-object track's fix at one frame (5 frames/s), walking east, as localization sends it."""
    return LocalizedObject(
        source=FixSource.DETECTION,
        object_id=f"t{obj}",
        tracked=True,
        asset="uav1",
        camera=f"c{obj % 4}",
        frame_seq=frame,
        capture_time=capture or T0 + timedelta(seconds=frame * 0.2),
        label=ObjectClass.PERSON,
        score=0.5 + (frame % 7) / 20,
        box=BBox(x1=10, y1=10, x2=30, y2=60),
        position=GeoPosition(
            lat=LAT0 + (obj % 100) * 1e-5, lon=LON0 + frame * 1e-6 if lon is None else lon, alt_m=30.0
        ),
        utm=UtmPosition(zone=34, hemisphere="N", easting=7e5, northing=4.2e6, epsg=32634),
        uncertainty=Uncertainty(
            ce90_m=2.0, le90_m=0.5, ellipse_major_m=1.0, ellipse_minor_m=1.0, ellipse_azimuth_deg=0.0
        ),
    )


def engine_rate(messages: list[LocalizedObject]) -> float:
    """Fixes per second through the lifecycle alone (one zone, a take every 100 fixes)."""
    zone = ZoneRule("z", "bench", [RING], frozenset(), True, 30.0, 3.0, Severity.WARNING)
    life = Lifecycle(LifecycleSettings(), lambda: [zone])
    start = time.perf_counter()
    for k, m in enumerate(messages):
        life.observe(m)
        if k % 100 == 99:
            life.committed(life.take())
    life.take()
    return len(messages) / (time.perf_counter() - start)


def absorbed(backend: Backend) -> int:
    """Fixes the lifecycle holds in running events."""
    with backend.lifecycle._lock:
        return sum(s.fixes for s in backend.lifecycle.active.values())


def pipeline_rate(backend: Backend, publisher: Bus, messages: list[LocalizedObject]) -> float:
    """Fixes per second from the first publish until all are stored and absorbed."""
    db = backend.store.db
    start = time.perf_counter()
    infos = [publisher.publish(topics.localized(m.asset, m.camera), m) for m in messages]
    for info in infos:
        info.wait_for_publish(60)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        done = backend.ingest.lifecycle is None or absorbed(backend) >= len(messages)
        if done and db["localized"].count_documents({}) >= len(messages):
            break
        time.sleep(0.05)
    else:
        raise RuntimeError("the back end did not absorb every fix in time")
    return len(messages) / (time.perf_counter() - start)


class AlertReader:
    """Reads the alerts channel of the live stream; records (receive wall time, alert) pairs."""

    def __init__(self, url: str, token: str) -> None:
        host, port = url.split("//")[1].split(":")
        self.conn = http.client.HTTPConnection(host, int(port), timeout=30)
        self.conn.request("GET", f"/api/v1/stream?channels=alerts&access_token={token}")
        self.response = self.conn.getresponse()
        if self.response.status != 200:
            raise RuntimeError(f"stream refused: {self.response.status}")
        self.alerts: queue.Queue[tuple[float, dict[str, Any]]] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        pending = ""
        try:
            while chunk := self.response.read1(65536):
                pending += chunk.decode()
                *lines, pending = pending.split("\n")
                for line in lines:
                    if line.startswith("data: "):
                        self.alerts.put((time.time(), json.loads(line[6:])))
        except (OSError, ValueError):
            return


def call(url: str, method: str, path: str, body: Any, token: str | None = None) -> Any:
    host, port = url.split("//")[1].split(":")
    conn = http.client.HTTPConnection(host, int(port), timeout=30)
    headers = {"Content-Type": "application/json"} | ({"Authorization": f"Bearer {token}"} if token else {})
    conn.request(method, path, json.dumps(body), headers)
    response = conn.getresponse()
    data = json.loads(response.read() or b"null")
    conn.close()
    if response.status >= 300:
        raise RuntimeError(f"{method} {path}: {response.status} {data}")
    return data


def alert_latencies(url: str, publisher: Bus, n: int) -> list[float]:
    """Milliseconds from a fix's capture time (now) to its zone alert on the live stream."""
    token = call(url, "POST", "/api/v1/auth/login", {"username": "admin", "password": PASSWORD})["token"]
    call(url, "POST", "/api/v1/zones", {"name": "bench", "geometry": {"type": "Polygon", "coordinates": [RING]}}, token)
    time.sleep(0.5)
    reader = AlertReader(url, token)
    time.sleep(0.5)
    out: list[float] = []
    for k in range(n):
        m = fix(100_000 + k, 0, capture=datetime.now(UTC), lon=23.6420)
        m = m.model_copy(update={"object_id": f"probe-{uuid.uuid4().hex[:8]}"})
        publisher.publish(topics.localized(m.asset, m.camera), m)
        received, alert = reader.alerts.get(timeout=10)
        out.append((received - datetime.fromisoformat(alert["raised_at"]).timestamp()) * 1000)
        time.sleep(0.05)
    reader.conn.close()
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--detections", type=int, default=20_000, help="localized fixes published")
    parser.add_argument("--objects", type=int, default=100, help="tracks they belong to")
    parser.add_argument("--alerts", type=int, default=50, help="alert latency probes")
    parser.add_argument("--quick", action="store_true", help="1,000 fixes of 20 tracks, 5 alert probes")
    args = parser.parse_args()
    if args.quick:
        args.detections, args.objects, args.alerts = 1000, 20, 5
    logging.basicConfig(level=logging.WARNING)
    per = max(1, args.detections // args.objects)
    messages = [fix(o, f) for f in range(per) for o in range(args.objects)]
    engine = engine_rate(messages)
    with tempfile.TemporaryDirectory(prefix="inus-bench-events-") as tmp, servers(Path(tmp)) as (mqtt_url, uri, db):
        settings = BackendSettings(
            mongo_uri=uri,
            database="bench_events",
            admin_password=PASSWORD,
            port=0,
            instance="bench",
            server="waitress" if importlib.util.find_spec("waitress") else "werkzeug",
            event_end_after_s=600,
        )
        publisher = Bus(BusSettings(url=mqtt_url), service="localization", instance="bench", persistent=False)
        publisher.start()
        baseline = Backend(settings.model_copy(update={"database": "bench_events_base"}), BusSettings(url=mqtt_url))
        baseline.ingest.lifecycle = None  # the same ingest without object events: what the lifecycle costs
        baseline.start()
        try:
            if not (baseline.bus.wait_connected(10) and publisher.wait_connected(10)):
                raise RuntimeError("not connected to the broker")
            base_rate = pipeline_rate(baseline, publisher, messages)
        finally:
            baseline.stop()
        backend = Backend(settings, BusSettings(url=mqtt_url)).start()
        http_server = HttpServer(backend.app, settings).start()
        try:
            if not backend.bus.wait_connected(10):
                raise RuntimeError("back end not connected to the broker")
            rate = pipeline_rate(backend, publisher, messages)
            events = backend.store.db["object_events"].count_documents({})
            latencies = alert_latencies(http_server.url, publisher, args.alerts)
        finally:
            publisher.stop()
            backend.stop()
            http_server.stop()
    result = {
        "detections_per_s": round(rate, 1),
        "engine_detections_per_s": round(engine, 1),
        "ingest_only_detections_per_s": round(base_rate, 1),
        "lifecycle_ratio": round(rate / base_rate, 3),
        "object_events": events,
        "alert_latency_p50_ms": round(statistics.median(latencies), 1),
        "alert_latency_p95_ms": round(statistics.quantiles(latencies, n=20)[-1], 1),
        "detections": len(messages),
        "objects": args.objects,
        "alerts": len(latencies),
        "database": db,
        "http_server": settings.server,
        "quick": args.quick,
    }
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
