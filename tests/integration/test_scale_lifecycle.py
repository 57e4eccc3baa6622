"""Event state that scales out: two back ends with a partitioned lifecycle, one killed mid-stream, store the same
objects, fixes and alerts as one back end, on the real broker (production config) and database.

One seeded stream of localized track fixes (four assets, three tracks each, one track lost and re-acquired after a
longer gap) walks people into a watched zone; asset statuses stall a stream and take an asset offline. A single
back end (the lifecycle on the shared subscription) stores it into one database. Two ``python -m
services.backend`` processes with two lifecycle partitions store it into another; once each holds a partition,
one is killed (SIGKILL) half-way through the stream, and the other takes its partition over (the lease expires,
it resumes the partition's MQTT session and the running events' state from the database).
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import threading
import time
import uuid
import zlib
from collections import Counter
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import pytest
from pymongo import MongoClient
from pymongo.database import Database

from bench.support.polling import wait_until
from services.backend.config import BackendSettings
from services.backend.service import Backend
from services.backend.store.keys import time_prefix
from shared.bus import Bus, BusSettings
from shared.contracts import topics
from shared.contracts.assets import AssetKind, AssetStatus, Availability, CameraInfo, StreamState
from shared.contracts.base import Message
from shared.contracts.common import BBox, GeoPosition, ObjectClass, UtmPosition
from shared.contracts.localization import FixSource, LocalizedObject, Uncertainty
from tests.fixtures.mosquitto import SecuredBroker, start_secured_broker

ROOT = Path(__file__).resolve().parents[2]
PASSWORD = "scale-lifecycle-pass-42"
ASSETS = ("uav1", "uav2", "mast1", "cam2")  # CRC-32 modulo 2: uav1, uav2 in partition 1; mast1, cam2 in 0
T0 = datetime(2026, 12, 1, 9, 0, tzinfo=UTC)
LAT0, LON0 = 37.9400, 23.6400
ZONE = [[[23.6410, 37.9390], [23.6430, 37.9390], [23.6430, 37.9410], [23.6410, 37.9410], [23.6410, 37.9390]]]
FIXES_PER_TRACK = 25
END_AFTER_S = 4.0
SETTINGS = {
    "event_end_after_s": END_AFTER_S,
    "event_sweep_s": 0.1,
    "ingest_batch_wait_ms": 2.0,
    "snapshot_frames": 0,
    "alert_rule_window_s": 0.0,
}
VOLATILE = frozenset({"stored_at", "seq", "timestamp"})
"""Fields that say when a copy was made or stored (a message's own time is when it was built)."""


@pytest.fixture
def brokers(tmp_path: Path) -> Iterator[tuple[SecuredBroker, SecuredBroker]]:
    """A broker for each run: retained statuses, partition sessions and the "backend" group outlive a run."""
    one = start_secured_broker(tmp_path / "broker-one")
    try:
        two = start_secured_broker(tmp_path / "broker-two")
        try:
            yield one, two
        finally:
            two.server.stop()
    finally:
        one.server.stop()


def bus_settings(broker: SecuredBroker, user: str, **kw: Any) -> BusSettings:
    creds = broker.users[user]
    return BusSettings(url=broker.url, username=creds.username, password=creds.password, **kw)


def fix(rnd: random.Random, asset: str, track: int, i: int, t: datetime, lon: float) -> LocalizedObject:
    label = ObjectClass.PERSON if rnd.random() < 0.8 else ObjectClass.VEHICLE
    return LocalizedObject(
        id=f"fix-{asset}-{track}-{i}",
        timestamp=t,
        source=FixSource.TRACK,
        object_id=f"{asset}.rgb.e18-m{track}",
        tracked=True,
        asset=asset,
        camera="rgb",
        frame_seq=i,
        capture_time=t,
        label=label,
        score=round(rnd.uniform(0.3, 0.95), 3),
        box=BBox(x1=10, y1=10, x2=30, y2=60),
        position=GeoPosition(lat=LAT0 + 0.0002 * track, lon=lon, alt_m=30.0),
        utm=UtmPosition(zone=34, hemisphere="N", easting=735000.0, northing=4202000.0, epsg=32634),
        uncertainty=Uncertainty(
            ce90_m=2.5, le90_m=0.5, ellipse_major_m=1.2, ellipse_minor_m=1.0, ellipse_azimuth_deg=10.0
        ),
        speed_mps=round(rnd.uniform(0.5, 2.0), 2) if rnd.random() < 0.5 else None,
        heading_deg=90.0,
    )


def status(asset: str, n: int, t: datetime, state: Availability, stream: StreamState) -> AssetStatus:
    camera = CameraInfo(camera="rgb", width=1280, height=720, stream=stream)
    return AssetStatus(
        id=f"status-{asset}-{n}", timestamp=t, asset=asset, kind=AssetKind.UAV, state=state, cameras=[camera]
    )


def stream() -> list[Message]:
    """The seeded stream in capture-time order: track fixes at 5 frames/s, and the assets' statuses."""
    rnd = random.Random(18)
    timed: list[tuple[datetime, Message]] = []
    for asset in ASSETS:
        for track in range(3):
            start = T0 + timedelta(seconds=rnd.uniform(0, 2))
            lon = LON0 + rnd.uniform(0.0, 0.0006)
            for i in range(FIXES_PER_TRACK):
                gap = 6.0 if (asset, track) == ("uav2", 1) and i >= 12 else 0.0  # lost, re-acquired: a new event
                t = start + timedelta(seconds=i * 0.2 + gap)
                lon += 0.00012 if track < 2 else 0.00001  # tracks 0 and 1 walk into the zone; 2 stays out
                timed.append((t, fix(rnd, asset, track, i, t, lon)))
        timed.append((T0, status(asset, 0, T0, Availability.ONLINE, StreamState.OK)))
    stalled, gone = T0 + timedelta(seconds=3), T0 + timedelta(seconds=5)
    timed.append((stalled, status("uav1", 1, stalled, Availability.ONLINE, StreamState.STALLED)))
    timed.append((stalled, status("mast1", 1, stalled, Availability.ONLINE, StreamState.STALLED)))
    timed.append((gone, status("cam2", 1, gone, Availability.OFFLINE, StreamState.STALLED)))
    timed.append((gone, status("uav2", 1, gone, Availability.OFFLINE, StreamState.STALLED)))
    timed.sort(key=lambda pair: (pair[0], pair[1].id))
    return [m for _, m in timed]


def topic_of(message: Message) -> str:
    if isinstance(message, LocalizedObject):
        return topics.localized(message.asset, message.camera)
    assert isinstance(message, AssetStatus)
    return topics.asset_status(message.asset)


def add_zone(db: Database[dict[str, Any]]) -> None:
    db["zones"].insert_one(
        {
            "_id": "zone-pier",
            "name": "pier",
            "geometry": {"type": "Polygon", "coordinates": ZONE},
            "classes": [],
            "on_entry": True,
            "dwell_s": 2.0,
            "max_speed_mps": None,
            "severity": "critical",
            "created_key": time_prefix(T0),
            "version": 1,
        }
    )


def publish(broker: SecuredBroker, messages: list[Message], halfway: threading.Event | None = None) -> None:
    fixes = Bus(bus_settings(broker, "localization"), service="localization", instance="sl-pub", persistent=False)
    statuses = Bus(bus_settings(broker, "ingest"), service="ingest", instance="sl-pub", persistent=False)
    try:
        for bus in (fixes, statuses):
            bus.start()
            assert bus.wait_connected(10)
        for n, message in enumerate(messages):
            bus = fixes if isinstance(message, LocalizedObject) else statuses
            bus.publish(topic_of(message), message).wait_for_publish(5)
            if halfway is not None and n == len(messages) // 2:
                halfway.set()
                time.sleep(0.3)  # the kill lands while the stream goes on
    finally:
        fixes.stop()
        statuses.stop()


def settled(db: Database[dict[str, Any]], fixes: int, events: int) -> bool:
    """Every fix stored, every object event stored and ended."""
    objects = db["object_events"]
    return (
        db["localized"].count_documents({}) == fixes
        and objects.count_documents({}) == events
        and objects.count_documents({"phase": "end"}) == events
    )


def contents(db: Database[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    out = {}
    for name in ("object_events", "alerts", "localized"):
        docs = [{k: v for k, v in d.items() if k not in VOLATILE} for d in db[name].find({})]
        out[name] = sorted(docs, key=lambda d: str(d["_id"]))
    return out


def differences(one: list[dict[str, Any]], two: list[dict[str, Any]]) -> list[str]:
    """What differs between two lists of documents, by id and field (for the assertion's message)."""
    a, b = {d["_id"]: d for d in one}, {d["_id"]: d for d in two}
    out = [f"{k}: only in the single run" for k in a.keys() - b.keys()]
    out += [f"{k}: only in the pair's run" for k in b.keys() - a.keys()]
    for k in a.keys() & b.keys():
        out += [
            f"{k} {f}: {a[k].get(f)!r:.300} != {b[k].get(f)!r:.300}"
            for f in a[k].keys() | b[k].keys()
            if a[k].get(f) != b[k].get(f)
        ]
    return out


def backend_process(
    broker: SecuredBroker, uri: str, database: str, instance: str, log: Path
) -> subprocess.Popen[bytes]:
    creds = broker.users["backend"]
    env = {
        **os.environ,
        "MQTT_URL": broker.url,
        "INUS_MQTT_USERNAME": creds.username,
        "INUS_MQTT_PASSWORD": creds.password,
        "MONGO_URI": uri,
        "INUS_BACKEND_DATABASE": database,
        "INUS_BACKEND_ADMIN_PASSWORD": PASSWORD,
        "INUS_BACKEND_PORT": "0",
        "INUS_BACKEND_SERVER": "werkzeug",
        "INUS_BACKEND_INSTANCE": instance,
        "INUS_BACKEND_LIFECYCLE_PARTITIONS": "2",
        "INUS_BACKEND_LIFECYCLE_LEASE_S": "1.0",
        **{f"INUS_BACKEND_{k.upper()}": str(v) for k, v in SETTINGS.items()},
    }
    with log.open("wb") as out:
        return subprocess.Popen([sys.executable, "-m", "services.backend"], cwd=ROOT, env=env, stdout=out, stderr=out)


def holders(db: Database[dict[str, Any]]) -> dict[str, str]:
    now = time.time()
    return {
        str(d["_id"]): str(d["owner"])
        for d in db["lifecycle_leases"].find({"_id": {"$in": ["p0", "p1"]}})
        if d["expires"] > now
    }


def test_two_partitioned_back_ends_one_killed_store_what_one_back_end_stores(
    brokers: tuple[SecuredBroker, SecuredBroker],
    mongo_client: MongoClient[dict[str, Any]],
    mongo_uri: str,
    tmp_path: Path,
) -> None:
    first, broker = brokers
    assert {zlib.crc32(a.encode()) % 2 for a in ASSETS} == {0, 1}, "the stream covers both partitions"
    messages = stream()
    fixes = sum(isinstance(m, LocalizedObject) for m in messages)
    events = len(ASSETS) * 3 + 1  # one event per track; the track lost for longer than END_AFTER_S makes two
    names = [f"scl_{uuid.uuid4().hex[:10]}" for _ in range(2)]
    one_db, two_db = (mongo_client[n] for n in names)
    try:
        # one back end, the lifecycle on the shared subscription
        add_zone(one_db)
        single = Backend(
            BackendSettings(
                mongo_uri=mongo_uri,
                database=names[0],
                admin_password=PASSWORD,
                server="werkzeug",
                instance="sl-one",
                **SETTINGS,  # type: ignore[arg-type]
            ),
            bus_settings(first, "backend"),
        ).start()
        try:
            assert single.wait_ready(10), single.bus.last_error
            publish(first, messages)
            assert wait_until(lambda: settled(one_db, fixes, events), timeout=END_AFTER_S + 10), "single not settled"
        finally:
            single.stop()

        # two back ends, two partitions; one is killed half-way
        add_zone(two_db)
        alerts_seen: Counter[str] = Counter()
        reader = Bus(bus_settings(broker, "backend"), service="backend", instance="sl-reader", persistent=False)
        reader.subscribe(topics.Filters.ALERTS, lambda d: alerts_seen.update([d.message.id]))
        reader.start()
        procs = {n: backend_process(broker, mongo_uri, names[1], n, tmp_path / f"{n}.log") for n in ("sl-a", "sl-b")}
        try:
            assert reader.wait_connected(10)
            split = wait_until(
                lambda: len(set(holders(two_db).values())) == 2, timeout=60
            )  # imports, on a busy machine
            assert split, f"each back end holds one partition: {holders(two_db)}"
            time.sleep(0.5)  # the partitions' sessions connect and subscribe
            victim = holders(two_db)["p1"]
            halfway = threading.Event()
            publisher = threading.Thread(target=publish, args=(broker, messages, halfway))
            publisher.start()
            assert halfway.wait(20)
            procs[victim].send_signal(signal.SIGKILL)
            publisher.join(30)
            survivor = next(n for n in procs if n != victim)
            assert wait_until(lambda: holders(two_db) == {"p0": survivor, "p1": survivor}, timeout=10), holders(two_db)
            assert wait_until(lambda: settled(two_db, fixes, events), timeout=END_AFTER_S + 15), "pair not settled"
            time.sleep(0.3)  # late duplicates, if any, would land now
        finally:
            for proc in procs.values():
                if proc.poll() is None:
                    proc.terminate()
            for proc in procs.values():
                proc.wait(15)
            reader.stop()

        one, two = contents(one_db), contents(two_db)
        assert len(one["localized"]) == fixes and two["localized"] == one["localized"]
        assert two["object_events"] == one["object_events"], differences(one["object_events"], two["object_events"])
        per_track = Counter(d["object_id"] for d in two["object_events"])
        assert len(per_track) == len(ASSETS) * 3 and max(per_track.values()) == 2 and sum(per_track.values()) == events
        kinds = Counter(d["kind"] for d in one["alerts"])
        assert kinds["zone_entry"] >= 4 and kinds["loitering"] >= 2 and kinds["stream_stalled"] == 4, kinds
        assert kinds["asset_offline"] == 2, kinds
        assert two["alerts"] == one["alerts"], differences(one["alerts"], two["alerts"])
        entries = Counter((d["event_id"], d["zone_id"]) for d in two["alerts"] if d["kind"] == "zone_entry")
        assert max(entries.values()) == 1, "one entry, one alert"
        assert alerts_seen and max(alerts_seen.values()) == 1, f"an alert published twice: {alerts_seen}"
        assert set(alerts_seen) <= {d["_id"] for d in two["alerts"]}
    finally:
        for name in names:
            mongo_client.drop_database(name)
