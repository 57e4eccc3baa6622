"""Back-end benchmark: MQTT QoS 1 -> store ingest beside raw insert_many, and REST latency on 100,000 events.

Starts its own Mosquitto (development config, unlimited queue) and nx-27017 (or uses ``MONGO_URI``):

    .venv/bin/python bench/backend.py [--events 20000] [--store 100000] [--requests 200]

Prints one JSON object on its last line with ``ingest_events_per_s`` (events published by another process while
the back end stores them), ``ingest_drain_events_per_s`` (a backlog queued at the broker, drained by the back end
alone), ``raw_insert_per_s`` (pymongo insert_many of the same documents into the same server, same indexes; the mean
of a run before and one after the ingest runs),
``ingest_ratio`` and ``rest_p95_ms`` (GET /api/v1/events: a filtered page of 100 from a store of 100,000).
"""

from __future__ import annotations

import argparse
import http.client
import importlib.util
import json
import logging
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import paho.mqtt.client as mqtt  # noqa: E402
from paho.mqtt.enums import CallbackAPIVersion  # noqa: E402
from pymongo import MongoClient  # noqa: E402

from broker.conf import DEVELOPMENT_CONF, render  # noqa: E402
from services.backend.config import BackendSettings  # noqa: E402
from services.backend.server import HttpServer  # noqa: E402
from services.backend.service import Backend  # noqa: E402
from services.backend.store.documents import message_doc  # noqa: E402
from services.backend.store.schema import ensure_schema  # noqa: E402
from services.stack.servers import LOOPBACK, find_mosquitto, find_nx, free_port, mongo_ping, nx_command, port_open  # noqa: E402
from shared.bus import BusSettings  # noqa: E402
from shared.contracts import topics  # noqa: E402
from shared.contracts.common import BBox, GeoPosition, ObjectClass, UtmPosition  # noqa: E402
from shared.contracts.localization import FixSource, LocalizedObject, Uncertainty  # noqa: E402

logger = logging.getLogger("bench.backend")

T0 = datetime(2026, 6, 1, 12, 0, tzinfo=UTC)
LABELS = (ObjectClass.PERSON, ObjectClass.VEHICLE, ObjectClass.VESSEL)
ASSETS = ("uav1", "uav2", "cam2")
PASSWORD = "bench-admin-password-1"
INSERT_CHUNK = 1000


def event(i: int, rnd: random.Random) -> LocalizedObject:
    """One synthetic localized object; times 50 ms apart, positions in a 0.1 degree square."""
    asset = ASSETS[i % len(ASSETS)]
    return LocalizedObject(
        source=FixSource.DETECTION,
        object_id=f"d{i}",
        asset=asset,
        camera="rgb",
        frame_seq=i,
        capture_time=T0 + timedelta(milliseconds=50 * i),
        label=LABELS[rnd.randrange(3)],
        score=round(rnd.random(), 3),
        box=BBox(x1=10, y1=20, x2=40, y2=90),
        position=GeoPosition(lat=37.9 + 0.1 * rnd.random(), lon=23.6 + 0.1 * rnd.random(), alt_m=12.0),
        utm=UtmPosition(zone=34, hemisphere="N", easting=733000.0, northing=4198000.0, epsg=32634),
        uncertainty=Uncertainty(
            ce90_m=4.2, le90_m=6.0, ellipse_major_m=2.5, ellipse_minor_m=1.5, ellipse_azimuth_deg=40.0
        ),
        speed_mps=1.2,
        heading_deg=90.0,
    )


def documents(messages: list[LocalizedObject], first_seq: int) -> list[dict[str, Any]]:
    """The documents the ingest writes for these messages."""
    now = datetime.now(UTC)
    return [message_doc(m, key=m.capture_time, seq=first_seq + k, stored_at=now) for k, m in enumerate(messages)]


@contextmanager
def process(command: list[str], ready: Any, workdir: Path, name: str) -> Iterator[None]:
    """A child server, waited for until ``ready()``, stopped afterwards."""
    log = (workdir / f"{name}.log").open("wb")
    child = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 30
        while not ready():
            if child.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"{name} did not start; see {workdir / (name + '.log')}")
            time.sleep(0.1)
        yield
    finally:
        child.terminate()
        try:
            child.wait(10)
        except subprocess.TimeoutExpired:
            child.kill()
        log.close()


@contextmanager
def servers(workdir: Path) -> Iterator[tuple[str, str, str]]:
    """(mqtt url, mongo uri, database server name): our own broker, and nx-27017 unless MONGO_URI is set."""
    binary = find_mosquitto()
    if binary is None:
        raise SystemExit("mosquitto is not installed (apt-get install mosquitto)")
    mqtt_port = free_port()
    conf = workdir / "mosquitto.conf"
    text = render(
        DEVELOPMENT_CONF.read_text(), ports={1883: mqtt_port}, host=LOOPBACK, values={"max_queued_messages": "0"}
    )
    conf.write_text(text)
    with process([binary, "-c", str(conf)], lambda: port_open(LOOPBACK, mqtt_port), workdir, "mosquitto"):
        external = os.environ.get("MONGO_URI")
        if external:
            yield f"mqtt://{LOOPBACK}:{mqtt_port}", external, "mongodb (MONGO_URI)"
            return
        mongo_port = free_port()
        uri = f"mongodb://{LOOPBACK}:{mongo_port}"
        command = nx_command(find_nx(), mongo_port, workdir / "nx")
        with process(command, lambda: mongo_ping(uri), workdir, "nx-27017"):
            yield f"mqtt://{LOOPBACK}:{mqtt_port}", uri, "nx-27017"


def publish_main(url: str, seed: int, count: int, offset: int) -> None:
    """Child process: publish ``count`` events with QoS 1 as fast as the broker takes them."""
    rnd = random.Random(seed)
    events = [event(offset + i, rnd) for i in range(count)]
    payloads = [(topics.localized(e.asset, e.camera), e.to_json()) for e in events]
    client = mqtt.Client(CallbackAPIVersion.VERSION2, client_id=f"bench-pub-{os.getpid()}", protocol=mqtt.MQTTv5)
    client.max_inflight_messages_set(1000)
    client.max_queued_messages_set(0)
    host, port = url.removeprefix("mqtt://").split(":")
    client.connect(host, int(port))
    client.loop_start()
    print("ready", flush=True)
    sys.stdin.readline()
    infos = [client.publish(topic, payload, qos=1) for topic, payload in payloads]
    for info in infos:
        info.wait_for_publish(120)
    client.disconnect()
    client.loop_stop()


def publish(url: str, seed: int, count: int, offset: int) -> subprocess.Popen[str]:
    """Start a publisher process (payloads prepared); it publishes when told ``go``."""
    child = subprocess.Popen(
        [
            sys.executable,
            __file__,
            "--publish",
            url,
            "--seed",
            str(seed),
            "--events",
            str(count),
            "--offset",
            str(offset),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert child.stdout is not None and child.stdout.readline().strip() == "ready"
    return child


def go(child: subprocess.Popen[str]) -> None:
    assert child.stdin is not None
    child.stdin.write("go\n")
    child.stdin.flush()


def stored(backend: Backend) -> float:
    """Events the back end has stored so far."""
    value = backend.metrics.registry.get_sample_value("inus_backend_messages_ingested_total", {"kind": "localized"})
    return value or 0.0


def wait_stored(backend: Backend, target: float, timeout_s: float = 300) -> float:
    """Wait until ``target`` events are stored; returns the time it happened."""
    deadline = time.monotonic() + timeout_s
    while stored(backend) < target:
        if time.monotonic() > deadline:
            raise RuntimeError(f"only {stored(backend)} of {target} events stored")
        time.sleep(0.005)
    return time.perf_counter()


def raw_insert_rate(uri: str, docs: list[dict[str, Any]]) -> float:
    """insert_many of the ingest's own documents into a collection with the same indexes."""
    client: MongoClient[dict[str, Any]] = MongoClient(uri, tz_aware=True)
    db = client["bench_raw"]
    db.drop_collection("localized")
    ensure_schema(db)
    started = time.perf_counter()
    for k in range(0, len(docs), INSERT_CHUNK):
        db["localized"].insert_many(docs[k : k + INSERT_CHUNK], ordered=False)
    elapsed = time.perf_counter() - started
    client.drop_database("bench_raw")
    client.close()
    return len(docs) / elapsed


def measure_live(backend: Backend, url: str, count: int) -> float:
    """Events/s stored while another process publishes them."""
    child = publish(url, 1, count, 0)
    before = stored(backend)
    started = time.perf_counter()
    go(child)
    finished = wait_stored(backend, before + count)
    child.wait(60)
    return count / (finished - started)


def measure_drain(settings: BackendSettings, url: str, count: int) -> float:
    """Events/s stored by a back end that returns to a backlog queued for its persistent session."""
    child = publish(url, 2, count, count)
    go(child)
    child.wait(120)
    backend = Backend(settings, BusSettings(url=url))
    started = time.perf_counter()
    backend.start()
    finished = wait_stored(backend, count)
    backend.stop()
    return count / (finished - started)


def fill(uri: str, database: str, total: int) -> int:
    """Top the events collection up to ``total`` with the ingest's documents; returns the count."""
    client: MongoClient[dict[str, Any]] = MongoClient(uri, tz_aware=True)
    coll = client[database]["localized"]
    have = coll.estimated_document_count()
    rnd = random.Random(3)
    for start in range(have, total, INSERT_CHUNK):
        batch = [event(start + 10_000_000 + i, rnd) for i in range(min(INSERT_CHUNK, total - start))]
        coll.insert_many(documents(batch, 10_000_000 + start), ordered=False)
    count = coll.estimated_document_count()
    client.close()
    return count


def rest_latency(base: str, token: str, n: int) -> tuple[float, float]:
    """p50 and p95 (ms) of filtered pages of 100 events over one keep-alive connection, following cursors."""
    parts = urlsplit(base)
    conn = http.client.HTTPConnection(parts.hostname or LOOPBACK, parts.port, timeout=30)
    headers = {"Authorization": f"Bearer {token}"}
    start = (T0 + timedelta(minutes=10)).isoformat().replace("+00:00", "Z")
    path = f"/api/v1/events?limit=100&label=person&min_score=0.3&bbox=23.6,37.9,23.68,37.98&start={start}"
    times: list[float] = []
    cursor = None
    for i in range(n):
        target = path if cursor is None or i % 2 == 0 else f"{path}&cursor={cursor}"
        began = time.perf_counter()
        conn.request("GET", target, headers=headers)
        response = conn.getresponse()
        body = json.loads(response.read())
        times.append((time.perf_counter() - began) * 1000)
        if response.status != 200 or len(body["items"]) != 100:
            raise RuntimeError(f"unexpected page: {response.status} {str(body)[:200]}")
        cursor = body["next_cursor"]
    conn.close()
    times.sort()
    return statistics.median(times), times[int(0.95 * (len(times) - 1))]


def login(base: str) -> str:
    """A session token of the initial admin."""
    parts = urlsplit(base)
    conn = http.client.HTTPConnection(parts.hostname or LOOPBACK, parts.port, timeout=30)
    body = json.dumps({"username": "admin", "password": PASSWORD})
    conn.request("POST", "/api/v1/auth/login", body, {"Content-Type": "application/json"})
    token: str = json.loads(conn.getresponse().read())["token"]
    conn.close()
    return token


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--events", type=int, default=20_000, help="events per ingest run")
    parser.add_argument("--store", type=int, default=100_000, help="events in the store for the REST test")
    parser.add_argument("--requests", type=int, default=200, help="REST requests measured")
    parser.add_argument("--publish", help=argparse.SUPPRESS)
    parser.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--offset", type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.publish:
        publish_main(args.publish, args.seed, args.events, args.offset)
        return 0
    logging.basicConfig(level=logging.WARNING)
    with tempfile.TemporaryDirectory(prefix="inus-bench-") as tmp, servers(Path(tmp)) as (mqtt_url, uri, server):
        settings = BackendSettings(
            mongo_uri=uri,
            database="bench_ingest",
            admin_password=PASSWORD,
            port=0,
            instance="bench",
            server="waitress" if importlib.util.find_spec("waitress") else "werkzeug",
        )
        client: MongoClient[dict[str, Any]] = MongoClient(uri)
        client.drop_database("bench_ingest")
        client.close()
        rnd = random.Random(9)
        raw_docs = documents([event(i, rnd) for i in range(args.events)], 1)
        raw_before = raw_insert_rate(uri, raw_docs)
        backend = Backend(settings, BusSettings(url=mqtt_url)).start()
        if not backend.bus.wait_connected(10):
            raise RuntimeError("back end did not connect to the broker")
        live_rate = measure_live(backend, mqtt_url, args.events)
        backend.stop()
        drain_rate = measure_drain(settings, mqtt_url, args.events)
        raw_after = raw_insert_rate(uri, raw_docs)
        raw = (raw_before + raw_after) / 2  # the machine's load drifts: compare with raw inserts on both sides
        total = fill(uri, "bench_ingest", args.store)
        backend = Backend(settings, BusSettings(url=mqtt_url)).start()
        server_http = HttpServer(backend.app, settings).start()
        token = login(server_http.url)
        p50, p95 = rest_latency(server_http.url, token, args.requests)
        backend.stop()
        server_http.stop()
    result = {
        "ingest_events_per_s": round(live_rate, 1),
        "ingest_drain_events_per_s": round(drain_rate, 1),
        "raw_insert_per_s": round(raw, 1),
        "raw_insert_before_after_per_s": [round(raw_before, 1), round(raw_after, 1)],
        "ingest_ratio": round(live_rate / raw, 3),
        "ingest_drain_ratio": round(drain_rate / raw, 3),
        "rest_p50_ms": round(p50, 2),
        "rest_p95_ms": round(p95, 2),
        "events_per_run": args.events,
        "store_events": total,
        "rest_requests": args.requests,
        "database": server,
        "http_server": settings.server,
    }
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
