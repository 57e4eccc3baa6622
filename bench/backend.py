"""Back-end benchmark: MQTT QoS 1 -> store ingest beside a raw pipeline doing the same writes, and REST latency.

Starts its own Mosquitto (development config, unlimited queue) and nx-27017 (or uses ``MONGO_URI``):

    .venv/bin/python bench/backend.py [--events 20000] [--store 100000] [--requests 200] [--quick]

Prints one JSON object on its last line with ``ingest_events_per_s`` (events published by another process while
the back end stores them), ``ingest_drain_events_per_s`` (a backlog queued at the broker, drained by the back end
alone), ``raw_pipeline_per_s`` (the bare engines doing what the ingest does with the same fixes: per batch of the
back end's batch size one sequence allocation, the object events' upserts, the fixes' ``insert_many`` into the same
server with the same indexes, and a QoS 1 publish of each object event with bare paho; the documents, updates and
payloads are built beforehand by the back end's own builders and lifecycle; the mean of a run before and one after
the ingest runs), ``ingest_ratio`` and ``rest_p95_ms`` (GET /api/v1/events: a filtered page of 100 from a store of
100,000). Losses are counted on both sides: ``ingest_lost`` (fixes or object events missing from the store after
the runs), ``raw_lost`` (every document it inserted or upserted that is missing, plus publications not
acknowledged). ``raw_side`` and ``ingest_side`` say what
each side did.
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
from collections import defaultdict
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pymongo import MongoClient, ReturnDocument, UpdateOne  # noqa: E402

from bench.support.paho import SIDE, close, raw_client  # noqa: E402
from bench.support.servers import servers  # noqa: E402
from services.backend.config import BackendSettings  # noqa: E402
from services.backend.ingest import lifecycle_writes  # noqa: E402
from services.backend.lifecycle.engine import Lifecycle, LifecycleSettings  # noqa: E402
from services.backend.server import HttpServer  # noqa: E402
from services.backend.service import Backend  # noqa: E402
from services.backend.store import fixes as fix_store  # noqa: E402
from services.backend.store.documents import message_doc  # noqa: E402
from services.backend.store.object_events import OBJECT_EVENTS  # noqa: E402
from services.backend.store.schema import ensure_schema  # noqa: E402
from services.backend.store.sequence import COUNTERS, STREAM  # noqa: E402
from services.backend.store.writes import Writes  # noqa: E402
from services.stack.servers import LOOPBACK  # noqa: E402
from shared.bus import BusSettings  # noqa: E402
from shared.contracts import topics  # noqa: E402
from shared.contracts.base import utc_now  # noqa: E402
from shared.contracts.common import BBox, GeoPosition, ObjectClass, UtmPosition  # noqa: E402
from shared.contracts.localization import FixSource, LocalizedObject, Uncertainty  # noqa: E402

logger = logging.getLogger("bench.backend")

T0 = datetime(2026, 6, 1, 12, 0, tzinfo=UTC)
LABELS = (ObjectClass.PERSON, ObjectClass.VEHICLE, ObjectClass.VESSEL)
ASSETS = ("uav1", "uav2", "cam2")
PASSWORD = "bench-admin-password-1"
INSERT_CHUNK = 1000
PUBLISH_INFLIGHT = 1000
KEYS = (
    "ingest_events_per_s",
    "ingest_drain_events_per_s",
    "raw_pipeline_per_s",
    "raw_pipeline_before_after_per_s",
    "ingest_ratio",
    "ingest_drain_ratio",
    "rest_p50_ms",
    "rest_p95_ms",
    "ingest_lost",
    "ingest_lost_by_kind",
    "raw_lost",
    "object_events_per_run",
    "events_per_run",
    "store_events",
    "rest_requests",
    "database",
    "http_server",
    "ingest_side",
    "raw_side",
    "quick",
)
"""The keys of the JSON object this bench prints."""
INGEST_SIDE = (
    "another process publishes the fixes (paho, QoS 1); the back end receives them through the bus (validated), "
    "batches them, builds each fix's document and the lifecycle's object events, allocates sequence numbers, "
    "upserts the events, inserts the fixes and publishes each object event (QoS 1) after storing it"
)
RAW_SIDE = (
    "the same documents, upserts and object-event payloads built beforehand by the back end's own builders, "
    "a batch of the back end's batch size at a time: one find_one_and_update for the sequence numbers, "
    f"bulk_write of the upserts (ordered=False), insert_many of the fixes (ordered=False), QoS 1 publish ({SIDE}) "
    "of each object event; every publication's acknowledgement is waited for; no MQTT receive"
)


def event(i: int, rnd: random.Random) -> LocalizedObject:
    """One synthetic fix, the first of its own track (so each makes a new object event, upserted and published:
    the same work on both sides, whatever the wall clock); times 50 ms apart, positions in a 0.1 degree square."""
    asset = ASSETS[i % len(ASSETS)]
    return LocalizedObject(
        source=FixSource.DETECTION,
        object_id=f"d{i}",
        tracked=True,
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


def publish_main(url: str, seed: int, count: int, offset: int) -> None:
    """Child process: publish ``count`` events with QoS 1 as fast as the broker takes them."""
    rnd = random.Random(seed)
    events = [event(offset + i, rnd) for i in range(count)]
    payloads = [(topics.localized(e.asset, e.camera), e.to_json()) for e in events]
    host, port = url.removeprefix("mqtt://").split(":")
    client = raw_client(host, int(port), f"bench-pub-{os.getpid()}", PUBLISH_INFLIGHT)
    print("ready", flush=True)
    sys.stdin.readline()
    infos = [client.publish(topic, payload, qos=1) for topic, payload in payloads]
    for info in infos:
        info.wait_for_publish(120)
    close(client)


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


@dataclass
class RawBatch:
    """What the ingest writes and publishes for one batch of fixes."""

    streamed: list[dict[str, Any]]
    """Documents that get a stream sequence number, in the order the ingest numbers them."""
    inserts: dict[str, list[dict[str, Any]]]
    """The same documents by collection (the ingest's ``apply`` inserts a collection at a time)."""
    updates: dict[str, list[UpdateOne]]
    publications: list[tuple[str, bytes]]
    event_ids: list[str]
    fixes: int


def raw_batches(messages: list[LocalizedObject], settings: BackendSettings, life: LifecycleSettings) -> list[RawBatch]:
    """The ingest's writes and publications for these fixes, built with its own builders and a lifecycle with the
    back end's settings ``life``, a batch of ``ingest_batch_max`` at a time."""
    lifecycle = Lifecycle(life, lambda: [])
    out = []
    for k in range(0, len(messages), settings.ingest_batch_max):
        now = utc_now()
        writes = Writes()
        chunk = messages[k : k + settings.ingest_batch_max]
        for message in chunk:
            lifecycle.observe(message)
            writes.extend(fix_store.localized_writes(message, now))
        outcome = lifecycle.take()
        writes.extend(lifecycle_writes(outcome, now))
        lifecycle.committed(outcome)
        updates: dict[str, list[UpdateOne]] = defaultdict(list)
        for collection, op in writes.updates:
            updates[collection].append(op)
        inserts: dict[str, list[dict[str, Any]]] = defaultdict(list)
        for collection, doc in writes.inserts + writes.streamed:
            inserts[collection].append(doc)
        publications = [(topics.object_events(e.asset, e.camera), e.to_json()) for e in outcome.published]
        streamed = [doc for _, doc in writes.streamed]
        out.append(RawBatch(streamed, dict(inserts), dict(updates), publications, list(outcome.stored), len(chunk)))
    return out


def raw_pipeline_rate(uri: str, mqtt_url: str, batches: list[RawBatch]) -> tuple[float, int]:
    """Fixes/s of the bare engines doing the ingest's writes and publications; and what they lost."""
    client: MongoClient[dict[str, Any]] = MongoClient(uri, tz_aware=True)
    client.drop_database("bench_raw")
    db = client["bench_raw"]
    ensure_schema(db)
    host, port = mqtt_url.removeprefix("mqtt://").split(":")
    publisher = raw_client(host, int(port), f"bench-raw-{os.getpid()}", PUBLISH_INFLIGHT)
    infos = []
    started = time.perf_counter()
    for batch in batches:
        counter = db[COUNTERS].find_one_and_update(
            {"_id": STREAM}, {"$inc": {"value": len(batch.streamed)}}, upsert=True, return_document=ReturnDocument.AFTER
        )
        if counter is None:
            raise RuntimeError("the sequence counter was not upserted")
        first = int(counter["value"]) - len(batch.streamed) + 1
        for offset, doc in enumerate(batch.streamed):
            doc["seq"] = first + offset
        for collection, ops in batch.updates.items():
            db[collection].bulk_write(ops, ordered=False)
        for collection, docs in batch.inserts.items():
            db[collection].insert_many(docs, ordered=False)
        infos += [publisher.publish(topic, payload, qos=1) for topic, payload in batch.publications]
    for info in infos:
        info.wait_for_publish(60)
    elapsed = time.perf_counter() - started
    expected: dict[str, int] = defaultdict(int)
    for batch in batches:
        for collection, docs in batch.inserts.items():
            expected[collection] += len(docs)
    lost = sum(not info.is_published() for info in infos)
    lost += sum(n - db[collection].count_documents({}) for collection, n in expected.items())
    lost += len({event_id for b in batches for event_id in b.event_ids}) - db[OBJECT_EVENTS].count_documents({})
    close(publisher)
    client.drop_database("bench_raw")
    client.close()
    return sum(b.fixes for b in batches) / elapsed, lost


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


def stored_counts(uri: str, database: str) -> tuple[int, int]:
    """(fixes, object events) in the back end's store."""
    client: MongoClient[dict[str, Any]] = MongoClient(uri)
    db = client[database]
    counts = db[fix_store.LOCALIZED].count_documents({}), db[OBJECT_EVENTS].count_documents({})
    client.close()
    return counts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--events", type=int, default=20_000, help="events per ingest run")
    parser.add_argument("--store", type=int, default=100_000, help="events in the store for the REST test")
    parser.add_argument("--requests", type=int, default=200, help="REST requests measured")
    parser.add_argument("--publish", help=argparse.SUPPRESS)
    parser.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--offset", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--quick", action="store_true", help="1,000 events, a store of 5,000, 20 requests")
    args = parser.parse_args()
    if args.quick:
        args.events, args.store, args.requests = 1000, 5000, 20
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
        backend = Backend(settings, BusSettings(url=mqtt_url))
        rnd = random.Random(9)
        batches = raw_batches([event(i, rnd) for i in range(args.events)], settings, backend.lifecycle.settings)
        raw_before, lost_before = raw_pipeline_rate(uri, mqtt_url, batches)
        backend.start()
        if not backend.bus.wait_connected(10):
            raise RuntimeError("back end did not connect to the broker")
        live_rate = measure_live(backend, mqtt_url, args.events)
        backend.stop()
        drain_rate = measure_drain(settings, mqtt_url, args.events)
        raw_after, lost_after = raw_pipeline_rate(uri, mqtt_url, batches)
        raw = (raw_before + raw_after) / 2  # the machine's load drifts: compare with raw runs on both sides
        fixes, object_events = stored_counts(uri, "bench_ingest")
        ingest_lost_by_kind = {"fixes": 2 * args.events - fixes, "object_events": 2 * args.events - object_events}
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
        "raw_pipeline_per_s": round(raw, 1),
        "raw_pipeline_before_after_per_s": [round(raw_before, 1), round(raw_after, 1)],
        "ingest_ratio": round(live_rate / raw, 3),
        "ingest_drain_ratio": round(drain_rate / raw, 3),
        "rest_p50_ms": round(p50, 2),
        "rest_p95_ms": round(p95, 2),
        "ingest_lost": sum(ingest_lost_by_kind.values()),
        "ingest_lost_by_kind": ingest_lost_by_kind,
        "raw_lost": lost_before + lost_after,
        "object_events_per_run": sum(len(b.event_ids) for b in batches),
        "events_per_run": args.events,
        "store_events": total,
        "rest_requests": args.requests,
        "database": server,
        "http_server": settings.server,
        "ingest_side": INGEST_SIDE,
        "raw_side": RAW_SIDE,
        "quick": args.quick,
    }
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
