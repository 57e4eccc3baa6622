"""Object events, zones and alerts on the real broker (users, ACL) and MongoDB-protocol server."""

from __future__ import annotations

import itertools
import json
import math
import random
import threading
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Any

import cv2
import numpy as np
import pytest

from bench.support.polling import wait_until
from services.backend.config import BackendSettings
from services.backend.service import Backend
from shared.bus import Bus, BusSettings, Delivery
from shared.contracts import topics
from shared.contracts.assets import AssetKind, AssetStatus, Availability
from shared.contracts.common import GeoPosition, ObjectClass
from shared.contracts.events import Alert, EventPhase, ObjectEvent
from shared.contracts.examples import EXAMPLES, FRAME
from shared.contracts.frames import FrameHeader
from shared.contracts.localization import FixSource, LocalizedObject
from shared.contracts.topics import TopicKind
from tests.fixtures.mosquitto import SecuredBroker

ADMIN_PASSWORD = "events-admin-pass-42"
PASSWORD = "long-enough-password-7"
INSTANCE = "itest"  # the suite's one back-end instance name (it takes over the shared-group session)
T0 = datetime(2026, 3, 1, 10, 0, 0, tzinfo=UTC)
LAT0, LON0 = 37.9400, 23.6400
ZONE = {
    "type": "Polygon",
    "coordinates": [
        [[23.6410, 37.9390], [23.6430, 37.9390], [23.6430, 37.9410], [23.6410, 37.9410], [23.6410, 37.9390]]
    ],
}


def creds(broker: SecuredBroker, user: str) -> BusSettings:
    c = broker.users[user]
    return BusSettings(url=broker.url, username=c.username, password=c.password)


@dataclass
class Env:
    backend: Backend
    client: Any
    tokens: dict[str, str]
    publisher: Bus
    camera_feed: Bus
    received: list[Delivery]
    lock: threading.Lock

    def call(self, method: str, url: str, role: str = "viewer", body: Any = None) -> Any:
        headers = {"Authorization": f"Bearer {self.tokens[role]}"}
        return self.client.open(url, method=method, json=body, headers=headers)

    def seen(self, kind: type[Any]) -> list[Any]:
        with self.lock:
            return [d.message for d in self.received if isinstance(d.message, kind)]


@pytest.fixture(scope="module")
def env(mqtt_broker: SecuredBroker, mongo_uri: str) -> Iterator[Env]:
    db_name = f"events_{uuid.uuid4().hex[:12]}"
    settings = BackendSettings(
        mongo_uri=mongo_uri,
        database=db_name,
        admin_password=ADMIN_PASSWORD,
        server="werkzeug",
        instance=INSTANCE,
        ingest_batch_wait_ms=2,
        stream_poll_s=0.05,
        token_cache_s=0,
        event_end_after_s=1.0,
        event_update_interval_s=0.5,
        event_sweep_s=0.1,
    )
    backend = Backend(settings, creds(mqtt_broker, "backend")).start()
    assert backend.bus.wait_connected(10), backend.bus.last_error
    client = backend.app.test_client()
    first: Any = client.post("/api/v1/auth/login", json={"username": "admin", "password": ADMIN_PASSWORD})
    admin: str = first.json["token"]
    tokens = {"admin": admin}
    for role in ("viewer", "officer"):
        made = client.post(
            "/api/v1/users",
            json={"username": f"{role}1", "role": role, "password": PASSWORD},
            headers={"Authorization": f"Bearer {admin}"},
        )
        assert made.status_code == 201, made.json
        login: Any = client.post("/api/v1/auth/login", json={"username": f"{role}1", "password": PASSWORD})
        tokens[role] = login.json["token"]
    publisher = Bus(creds(mqtt_broker, "localization"), service="localization", instance="ev", persistent=False)
    # a C2 consumer of the published tree (the back-end account reads it all; its own presence topic is allowed)
    reader = Bus(creds(mqtt_broker, "backend"), service="backend", instance="evreader", persistent=False)
    received: list[Delivery] = []
    lock = threading.Lock()

    def keep(delivery: Delivery) -> None:
        with lock:
            received.append(delivery)

    camera_feed = Bus(creds(mqtt_broker, "ingest"), service="ingest", instance="ev", persistent=False)
    reader.subscribe(topics.Filters.OBJECT_EVENTS, keep)
    reader.subscribe(topics.Filters.ALERTS, keep)
    for bus in (publisher, reader, camera_feed):
        bus.start()
        assert bus.wait_connected(10)
    backend.hub.attach()
    try:
        yield Env(backend, client, tokens, publisher, camera_feed, received, lock)
    finally:
        backend.hub.detach()
        for bus in (publisher, reader, camera_feed):
            bus.stop()
        backend.store.client.drop_database(db_name)
        backend.stop()


def fix(i: int, camera: str, object_id: str, *, lon_step: float = 1e-5) -> LocalizedObject:
    base = EXAMPLES[TopicKind.LOCALIZED].model_dump()
    fields = {
        "id": uuid.uuid4().hex,
        "timestamp": datetime.now(UTC),
        "source": FixSource.TRACK,
        "object_id": object_id,
        "asset": "uav1",
        "camera": camera,
        "frame_seq": i,
        "capture_time": T0 + timedelta(seconds=i * 0.2),
        "label": ObjectClass.PERSON,
        "score": 0.95 if i == 40 else 0.6,
        "speed_mps": None,
        "heading_deg": None,
        "position": GeoPosition(lat=LAT0, lon=LON0 + i * lon_step, alt_m=30.0),
    }
    return LocalizedObject.model_validate({**base, **fields})


def publish_all(env: Env, messages: list[LocalizedObject]) -> None:
    infos = [env.publisher.publish(topics.localized(m.asset, m.camera), m) for m in messages]
    for info in infos:
        info.wait_for_publish(5)


def streamed(env: Env, after: int, channel: str, needle: str, count: int) -> list[str]:
    """Entries of a live-stream channel mentioning ``needle``, read until ``count`` arrived (or 10 s)."""
    found: list[str] = []
    deadline = time.monotonic() + 10
    while len(found) < count and time.monotonic() < deadline:
        entries, after = env.backend.hub.read(after, [channel], timeout=0.5)
        found += [e.data for e in entries if needle in e.data]
    return found


def objects(env: Env, camera: str) -> list[dict[str, Any]]:
    response = env.call("GET", f"/api/v1/objects?camera={camera}")
    assert response.status_code == 200, response.json
    items: list[dict[str, Any]] = response.json["items"]
    return items


def test_object_seen_30_s_at_5_fps_is_one_event_with_a_trajectory(env: Env) -> None:
    camera, object_id = "ev30", f"t-{uuid.uuid4().hex[:6]}"
    after = env.backend.hub.head
    publish_all(env, [fix(i, camera, object_id) for i in range(150)])
    ended = wait_until(lambda: [o for o in objects(env, camera) if o["phase"] == "end"])
    assert len(objects(env, camera)) == 1 and len(ended) == 1
    event = ObjectEvent.model_validate(ended[0])
    assert event.fixes == 150 and event.object_id == object_id
    assert event.first_seen == T0 and event.last_seen == T0 + timedelta(seconds=29.8)
    assert 29 <= len(event.trajectory) <= 31
    assert event.best_score == 0.95 and event.best_frame_seq == 40
    assert event.speed_mps is not None and 4.0 < event.speed_mps < 4.8
    assert env.call("GET", f"/api/v1/objects/{event.event_id}").json["fixes"] == 150
    on_bus = wait_until(lambda: [m for m in env.seen(ObjectEvent) if m.camera == camera and m.phase is EventPhase.END])
    assert on_bus
    lifecycle = [m for m in env.seen(ObjectEvent) if m.camera == camera]
    assert {m.event_id for m in lifecycle} == {event.event_id}
    assert lifecycle[0].phase is EventPhase.NEW and lifecycle[-1].phase is EventPhase.END
    assert len(lifecycle) < 30  # new, rate-limited updates, end: not one message per fix
    live = [json.loads(e) for e in streamed(env, after, "objects", object_id, len(lifecycle))]
    assert [(e["phase"], e["fixes"]) for e in live] == [(m.phase.value, m.fixes) for m in lifecycle]


def test_person_walking_into_a_zone_raises_one_alert_an_officer_acknowledges(env: Env) -> None:
    body = {"name": "pier", "geometry": ZONE, "classes": ["person"], "severity": "critical"}
    assert env.call("POST", "/api/v1/zones", "viewer", body).status_code == 403
    made = env.call("POST", "/api/v1/zones", "officer", body)
    assert made.status_code == 201, made.json
    zone_id = made.json["id"]
    assert made.json["created_by"] == "officer1"
    after = env.backend.hub.head
    camera, object_id = "evzone", f"p-{uuid.uuid4().hex[:6]}"
    publish_all(env, [fix(i, camera, object_id, lon_step=2e-5) for i in range(150)])  # walks east, through the zone
    assert wait_until(lambda: [o for o in objects(env, camera) if o["fixes"] == 150])
    listed = env.call("GET", "/api/v1/alerts?open=true").json["items"]
    mine = [a for a in listed if a["zone_id"] == zone_id]
    assert len(mine) == 1 and mine[0]["kind"] == "zone_entry" and mine[0]["severity"] == "critical"
    alert_id = mine[0]["id"]
    assert streamed(env, after, "alerts", alert_id, 1), "the alert reached the live stream"
    assert wait_until(lambda: [a for a in env.seen(Alert) if a.id == alert_id])
    assert env.call("POST", f"/api/v1/alerts/{alert_id}/ack", "viewer").status_code == 403
    acked = env.call("POST", f"/api/v1/alerts/{alert_id}/ack", "officer", {})
    assert acked.status_code == 200, acked.json
    assert acked.json["acknowledged_by"] == "officer1" and acked.json["acknowledged_at"]
    assert env.call("POST", f"/api/v1/alerts/{alert_id}/ack", "officer", {}).status_code == 409
    pushed = streamed(env, after, "alerts", alert_id, 2)
    assert len(pushed) == 2 and '"acknowledged_by":"officer1"' in pushed[-1]
    assert env.call("POST", "/api/v1/alerts/nope/ack", "officer", {}).status_code == 404
    assert not [a for a in env.call("GET", "/api/v1/alerts?open=true").json["items"] if a["id"] == alert_id]
    assert wait_until(lambda: [a for a in env.seen(Alert) if a.id == alert_id and a.acknowledged_by == "officer1"])
    assert len([a for a in env.seen(Alert) if a.zone_id == zone_id and a.acknowledged_by is None]) == 1


def test_one_object_walking_along_a_zone_boundary_raises_one_entry(env: Env) -> None:
    west, south = 23.6500, 37.9500
    fence = [
        [[west, south], [west + 0.002, south], [west + 0.002, south + 0.002], [west, south + 0.002], [west, south]]
    ]
    body = {"name": "fence", "geometry": {"type": "Polygon", "coordinates": fence}, "classes": ["person"]}
    made = env.call("POST", "/api/v1/zones", "officer", body)
    assert made.status_code == 201, made.json
    zone_id = made.json["id"]
    m_lon = 1 / (111_195.0 * math.cos(math.radians(south)))
    rng = random.Random(11)
    camera, object_id = "evfence", f"uav1.evfence.{uuid.uuid4().hex[:10]}-m1"
    walk = []
    for i in range(150):  # north along the west edge, 1 m inside it, with 1 m of localization noise
        f = fix(i, camera, object_id)
        east_m = 1.0 + rng.gauss(0.0, 1.0)
        position = GeoPosition(lat=south + 2e-4 + i * 1e-5, lon=west + east_m * m_lon, alt_m=30.0)
        walk.append(f.model_copy(update={"position": position}))
    crossings = sum((a.position.lon >= west) != (b.position.lon >= west) for a, b in itertools.pairwise(walk))
    assert crossings > 10  # the raw fixes flap across the boundary
    publish_all(env, walk)
    assert wait_until(lambda: [o for o in objects(env, camera) if o["fixes"] == 150])
    stored = [a for a in env.call("GET", "/api/v1/alerts?limit=100").json["items"] if a["zone_id"] == zone_id]
    assert [a["kind"] for a in stored] == ["zone_entry"]
    assert wait_until(lambda: [a for a in env.seen(Alert) if a.zone_id == zone_id])
    time.sleep(0.5)
    assert len([a for a in env.seen(Alert) if a.zone_id == zone_id]) == 1


def test_detections_of_no_confirmed_track_make_no_object(env: Env) -> None:
    camera = "evuntracked"
    untracked = [
        fix(i, camera, f"{uuid.uuid4().hex}:mot:0").model_copy(update={"source": FixSource.DETECTION, "tracked": False})
        for i in range(5)
    ]
    confirmed = fix(10, camera, f"uav1.{camera}.{uuid.uuid4().hex[:10]}-m1")
    publish_all(env, [*untracked, confirmed])
    assert wait_until(lambda: objects(env, camera))
    time.sleep(0.3)
    assert [o["object_id"] for o in objects(env, camera)] == [confirmed.object_id]
    fixes = env.call("GET", f"/api/v1/events?camera={camera}").json["items"]
    assert len(fixes) == 6  # the fixes themselves are stored


def test_zone_edits_are_validated_audited_and_streamed(env: Env) -> None:
    bad = {"name": "x", "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [1, 1], [0, 0]]]}}
    assert env.call("POST", "/api/v1/zones", "officer", bad).status_code == 400
    after = env.backend.hub.head
    made = env.call("POST", "/api/v1/zones", "officer", {"name": "gate", "geometry": ZONE}).json
    path = f"/api/v1/zones/{made['id']}"
    patched = env.call("PATCH", path, "officer", {"name": "gate 2", "dwell_s": 30})
    assert patched.status_code == 200 and patched.json["version"] == 2 and patched.json["dwell_s"] == 30
    assert env.call("PATCH", path, "viewer", {"name": "no"}).status_code == 403
    assert env.call("DELETE", path, "officer").status_code == 204
    assert env.call("GET", path).status_code == 404
    history = env.call("GET", f"{path}/history").json["items"]
    assert [(h["action"], h["by"], h["version"]) for h in history] == [
        ("created", "officer1", 1),
        ("updated", "officer1", 2),
        ("deleted", "officer1", 2),
    ]
    mine = streamed(env, after, "zones", made["id"], 3)
    assert len(mine) == 3 and '"deleted":true' in mine[-1]


def test_asset_going_offline_raises_an_alert(env: Env) -> None:
    asset = f"a{uuid.uuid4().hex[:6]}"
    for state in (Availability.ONLINE, Availability.OFFLINE):
        status = AssetStatus(asset=asset, kind=AssetKind.UAV, state=state, reason="link lost")
        env.publisher.publish(topics.asset_status(asset), status).wait_for_publish(5)
    found = wait_until(lambda: [a for a in env.seen(Alert) if a.asset == asset])
    assert [a.kind.value for a in found] == ["asset_offline"] and "link lost" in found[0].message
    listed = env.call("GET", "/api/v1/alerts?kind=asset_offline").json["items"]
    assert [a["asset"] for a in listed].count(asset) == 1


def test_snapshot_is_the_crop_of_the_best_scored_fix(env: Env) -> None:
    camera, object_id = "evsnap", f"s-{uuid.uuid4().hex[:6]}"
    image = np.zeros((480, 640, 3), np.uint8)
    image[100:300, 200:260] = (0, 0, 255)
    jpeg = cv2.imencode(".jpg", image)[1].tobytes()
    fixes = [fix(i, camera, object_id) for i in range(3)]
    box = {"x1": 200.0, "y1": 100.0, "x2": 260.0, "y2": 300.0}
    fixes = [
        LocalizedObject.model_validate({**f.model_dump(), "box": box, "score": s})
        for f, s in zip(fixes, (0.5, 0.9, 0.6), strict=True)
    ]
    # the fixes first, so that each best fix waits for its frame: frames travel on the lossy lane, and a frame
    # that went by before its fix (or was dropped under load) is never waited for
    publish_all(env, fixes)
    assert wait_until(lambda: objects(env, camera))
    for seq in range(3):
        ref = FRAME.model_copy(update={"asset": "uav1", "camera": camera, "seq": seq, "width": 640, "height": 480})
        env.camera_feed.publish_frame(FrameHeader(frame=ref), jpeg).wait_for_publish(5)
        time.sleep(0.1)
    response = wait_until(
        lambda: (
            (r := env.call("GET", f"/api/v1/objects/{object_id}/snapshot")).status_code == 200
            and env.backend.store.db["snapshots"].find_one({"object_id": object_id, "frame_seq": 1})
            and r
        )
    )
    assert response and response.mimetype == "image/jpeg"
    crop = cv2.imdecode(np.frombuffer(response.data, np.uint8), cv2.IMREAD_COLOR)
    assert crop is not None and crop.shape[0] > crop.shape[1] and max(crop.shape[:2]) <= 160
    event = objects(env, camera)[0]
    by_event = env.call("GET", f"/api/v1/objects/{event['event_id']}/snapshot")
    assert by_event.status_code == 200 and by_event.data == response.data
    old_path = env.call("GET", f"/api/v1/events/{event['event_id']}/snapshot")  # kept for C2 clients
    assert old_path.status_code == 200 and old_path.data == response.data
    stored = env.backend.store.db["snapshots"].find_one({"_id": event["event_id"]})
    assert stored is not None and stored["frame_seq"] == 1 and stored["score"] == 0.9
    assert env.call("GET", "/api/v1/objects/none-such/snapshot").status_code == 404
    fixes_only = fix(0, camera, f"n-{uuid.uuid4().hex[:6]}").model_copy(update={"frame_seq": 999})
    publish_all(env, [fixes_only])
    assert wait_until(lambda: objects(env, camera) and len(objects(env, camera)) == 2)
    assert env.call("GET", f"/api/v1/objects/{fixes_only.object_id}/snapshot").status_code == 204  # no frame yet
