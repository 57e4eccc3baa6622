"""The back end against the real broker (users, ACL) and MongoDB-protocol server: ingest, REST, commands, roles."""

from __future__ import annotations

import csv
import io
import re
import threading
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Any

import pytest
from pymongo import MongoClient

from bench.support.polling import wait_until
from services.backend.config import BackendSettings
from services.backend.service import Backend
from shared.bus import Bus, BusSettings, Delivery
from shared.bus.status import StatusReporter
from shared.contracts import topics
from shared.contracts.assets import Availability
from shared.contracts.base import new_id
from shared.contracts.commands import AckStatus, CommandAck
from shared.contracts.common import GeoPosition, ObjectClass
from shared.contracts.examples import EXAMPLES, FRAME
from shared.contracts.localization import FixSource, LocalizedObject
from shared.contracts.topics import CommandKind, TopicKind
from shared.contracts.tracks import TrackState, TrackUpdate
from shared.contracts.usv import Obstacle, ObstacleReport, ObstacleSize
from shared.staleness import Staleness
from tests.fixtures.mosquitto import SecuredBroker

ADMIN_PASSWORD = "integration-admin-pass-42"
PASSWORD = "long-enough-password-7"
T0 = datetime(2026, 3, 1, 10, 0, 0, tzinfo=UTC)
# One instance name for every back end of the suite: each takes over the persistent session (and its share of
# the "backend" group) of the one before, instead of leaving an offline member that would keep half the messages.
INSTANCE = "itest"


def bus_settings(broker: SecuredBroker, user: str) -> BusSettings:
    creds = broker.users[user]
    return BusSettings(url=broker.url, username=creds.username, password=creds.password)


@dataclass
class Env:
    """A running back end, its HTTP client, tokens per role and publishers."""

    backend: Backend
    client: Any  # the Flask test client; its responses' .json is untyped
    db_name: str
    mongo: MongoClient[dict[str, Any]]
    tokens: dict[str, str]
    publisher: Bus
    tracking: Bus
    commands_seen: list[Delivery]

    def get(self, url: str, role: str = "viewer", headers: dict[str, str] | None = None) -> Any:
        return self.client.get(url, headers={"Authorization": f"Bearer {self.tokens[role]}", **(headers or {})})

    def post(self, url: str, body: Any, role: str = "officer") -> Any:
        return self.client.post(url, json=body, headers={"Authorization": f"Bearer {self.tokens[role]}"})

    def publish(self, message: Any) -> None:
        self.publisher.publish(topic_of(message), message).wait_for_publish(5)


def topic_of(message: Any) -> str:
    if isinstance(message, LocalizedObject):
        return topics.localized(message.asset, message.camera)
    if isinstance(message, TrackUpdate):
        return topics.tracks(message.frame.asset, message.frame.camera)
    if isinstance(message, CommandAck):
        return topics.command_ack(message.asset, message.camera)
    if isinstance(message, ObstacleReport):
        return topics.obstacles(message.group)
    kind = next(k for k, v in EXAMPLES.items() if type(v) is type(message))
    if kind is TopicKind.TELEMETRY or kind is TopicKind.ASSET_STATUS:
        builder = topics.telemetry if kind is TopicKind.TELEMETRY else topics.asset_status
        return builder(message.asset)
    raise AssertionError(f"no topic for {type(message).__name__}")


def make_settings(db_name: str, mongo_uri: str, **extra: Any) -> BackendSettings:
    return BackendSettings(
        mongo_uri=mongo_uri,
        database=db_name,
        admin_password=ADMIN_PASSWORD,
        server="werkzeug",
        instance=INSTANCE,
        command_timeout_s=1.0,
        ingest_batch_wait_ms=2,
        stream_poll_s=0.05,
        token_cache_s=0,
        login_backoff_s=60.0,  # a back-off that cannot run out while the login test runs, however loaded
        **extra,
    )


def login(client: Any, username: str, password: str) -> str:
    response = client.post("/api/v1/auth/login", json={"username": username, "password": password})
    assert response.status_code == 200, response.json
    token: str = response.json["token"]
    return token


@pytest.fixture(scope="module")
def env(mqtt_broker: SecuredBroker, mongo_uri: str) -> Iterator[Env]:
    db_name = f"backend_{uuid.uuid4().hex[:12]}"
    backend = Backend(make_settings(db_name, mongo_uri), bus_settings(mqtt_broker, "backend")).start()
    assert backend.bus.wait_connected(10), backend.bus.last_error
    client = backend.app.test_client()
    admin = login(client, "admin", ADMIN_PASSWORD)
    tokens = {"admin": admin}
    for role in ("viewer", "officer"):
        created = client.post(
            "/api/v1/users",
            json={"username": f"{role}1", "role": role, "password": PASSWORD},
            headers={"Authorization": f"Bearer {admin}"},
        )
        assert created.status_code == 201, created.json
        tokens[role] = login(client, f"{role}1", PASSWORD)
    # The localization account: the one that may publish localized objects (and, as every service, the rest).
    publisher = Bus(
        bus_settings(mqtt_broker, "localization"), service="localization", instance="itest", persistent=False
    )
    tracking = Bus(bus_settings(mqtt_broker, "tracking"), service="tracking", instance="itest", persistent=False)
    seen: list[Delivery] = []
    tracking.subscribe(topics.Filters.COMMANDS, seen.append)
    publisher.start()
    tracking.start()
    assert publisher.wait_connected(10) and tracking.wait_connected(10)
    mongo: MongoClient[dict[str, Any]] = MongoClient(mongo_uri, tz_aware=True)
    try:
        yield Env(backend, client, db_name, mongo, tokens, publisher, tracking, seen)
    finally:
        publisher.stop()
        tracking.stop()
        backend.stop()
        mongo.drop_database(db_name)
        mongo.close()


def localized(i: int, **changes: Any) -> LocalizedObject:
    base = EXAMPLES[TopicKind.LOCALIZED]
    fields = {
        "id": new_id(),
        "timestamp": datetime.now(UTC),
        "object_id": f"det-{i}",
        "frame_seq": i,
        "capture_time": T0 + timedelta(seconds=i),
        "position": GeoPosition(lat=37.90 + i * 0.001, lon=23.60 + i * 0.001, alt_m=10.0),
    }
    fields.update(changes)
    return LocalizedObject.model_validate({**base.model_dump(), **fields})


def events_of(env: Env, query: str = "") -> list[dict[str, Any]]:
    response = env.get(f"/api/v1/events?limit=1000{query}")
    assert response.status_code == 200, response.json
    items: list[dict[str, Any]] = response.json["items"]
    return items


def test_published_events_are_stored_once_and_listed(env: Env) -> None:
    camera = "dup"
    messages = [localized(i, camera=camera) for i in range(5)]
    for message in messages:
        env.publish(message)
    env.publish(messages[0])
    env.publish(messages[0])
    found = wait_until(lambda: len(events_of(env, f"&camera={camera}")) == 5 and events_of(env, f"&camera={camera}"))
    assert [e["id"] for e in found] == [m.id for m in reversed(messages)]
    stored = env.mongo[env.db_name]["localized"].count_documents({"_id": messages[0].id})
    assert stored == 1
    one = env.get(f"/api/v1/events/{messages[2].id}")
    assert one.status_code == 200
    back = LocalizedObject.model_validate(one.json)
    assert back.model_dump(exclude={"timestamp"}) == messages[2].model_dump(exclude={"timestamp"})
    assert abs(back.timestamp - messages[2].timestamp) < timedelta(milliseconds=1)  # BSON dates keep milliseconds


def test_filters_pagination_geojson_and_csv(env: Env) -> None:
    camera = "filt"
    labels = [ObjectClass.PERSON, ObjectClass.VEHICLE, ObjectClass.VESSEL]
    messages = [
        localized(i, camera=camera, label=labels[i % 3], score=0.1 + 0.08 * i, asset="uav1" if i < 6 else "cam2")
        for i in range(11)
    ]
    for message in messages:
        env.publish(message)
    assert wait_until(lambda: len(events_of(env, f"&camera={camera}")) == 11)

    persons = events_of(env, f"&camera={camera}&label=person")
    assert {e["label"] for e in persons} == {"person"} and len(persons) == 4
    several = events_of(env, f"&camera={camera}&label=person,vessel")
    assert len(several) == 7
    strong = events_of(env, f"&camera={camera}&min_score=0.5")
    assert all(e["score"] >= 0.5 for e in strong) and len(strong) == sum(m.score >= 0.5 for m in messages)
    cam2 = events_of(env, f"&camera={camera}&asset=cam2")
    assert {e["asset"] for e in cam2} == {"cam2"} and len(cam2) == 5
    start, end = (T0 + timedelta(seconds=3)).isoformat(), (T0 + timedelta(seconds=7)).isoformat()
    window = events_of(env, f"&camera={camera}&start={start.replace('+', '%2B')}&end={end.replace('+', '%2B')}")
    assert sorted(e["frame_seq"] for e in window) == [3, 4, 5, 6]
    box = "23.6025,37.9025,23.6065,37.9065"
    inside = events_of(env, f"&camera={camera}&bbox={box}")
    assert sorted(e["frame_seq"] for e in inside) == [3, 4, 5, 6]

    seen: list[str] = []
    cursor = ""
    for _ in range(10):
        page = env.get(f"/api/v1/events?camera={camera}&limit=3&sort=time{cursor}").json
        seen += [e["id"] for e in page["items"]]
        if page["next_cursor"] is None:
            break
        cursor = f"&cursor={page['next_cursor']}"
    assert seen == [m.id for m in messages]
    first = env.get(f"/api/v1/events?camera={camera}&limit=3").json
    other = env.get(f"/api/v1/events?camera={camera}&label=person&limit=3&cursor={first['next_cursor']}")
    assert other.status_code == 400 and other.json["error"]["code"] == "invalid_cursor"

    geo = env.get(f"/api/v1/events?camera={camera}&limit=2&format=geojson")
    assert geo.status_code == 200 and geo.mimetype == "application/geo+json"
    assert geo.json["type"] == "FeatureCollection" and len(geo.json["features"]) == 2
    newest = messages[-1]
    assert geo.json["features"][0]["geometry"]["coordinates"][:2] == [newest.position.lon, newest.position.lat]
    accepted = env.get(f"/api/v1/events?camera={camera}&limit=1", headers={"Accept": "application/geo+json"})
    assert accepted.json["type"] == "FeatureCollection"

    exported = env.get(f"/api/v1/events?camera={camera}&format=csv&sort=time")
    assert exported.status_code == 200 and exported.mimetype == "text/csv"
    rows = list(csv.DictReader(io.StringIO(exported.data.decode())))
    assert [r["id"] for r in rows] == [m.id for m in messages]
    assert float(rows[0]["position.lat"]) == messages[0].position.lat
    limited = env.get(f"/api/v1/events?camera={camera}&format=csv&sort=time&limit=4")
    assert [r["id"] for r in csv.DictReader(io.StringIO(limited.data.decode()))] == [m.id for m in messages[:4]]


def test_assets_telemetry_tracks_and_obstacles(env: Env) -> None:
    status = EXAMPLES[TopicKind.ASSET_STATUS].model_copy(update={"id": new_id(), "timestamp": datetime.now(UTC)})
    env.publish(status)
    samples = [
        EXAMPLES[TopicKind.TELEMETRY].model_copy(
            update={"id": new_id(), "sample_time": T0 + timedelta(seconds=0.25 * i)}
        )
        for i in range(12)
    ]
    for sample in samples:
        env.publish(sample)
    asset = wait_until(lambda: (a := env.get("/api/v1/assets/uav1").json).get("telemetry") and a)
    assert asset["state"] == Availability.ONLINE.value and asset["cameras"][0]["camera"] == "rgb"
    assert wait_until(lambda: env.get("/api/v1/assets/uav1").json["telemetry"]["id"] == samples[-1].id)
    track = env.get("/api/v1/assets/uav1/telemetry?sort=time").json["items"]
    assert [s["id"] for s in track] == [samples[0].id, samples[4].id, samples[8].id]

    track_id = f"trk-{uuid.uuid4().hex[:8]}"
    update = EXAMPLES[TopicKind.TRACKS].model_copy(
        update={"id": new_id(), "track_id": track_id, "state": TrackState.TRACKING}
    )
    env.publish(update)
    for i in range(4):
        env.publish(
            localized(
                i,
                source=FixSource.TRACK,
                object_id=track_id,
                camera=FRAME.camera,
                capture_time=T0 + timedelta(seconds=2 * i),
                position=GeoPosition(lat=37.9 + 0.0001 * i, lon=23.6, alt_m=5.0),
                speed_mps=None,  # localization gives none while its estimate is too uncertain
                heading_deg=None,
            )
        )
    detail = wait_until(lambda: len((t := env.get(f"/api/v1/tracks/{track_id}").json).get("trajectory", [])) == 4 and t)
    assert detail["state"] == "tracking" and detail["tracker"] == "CSRT"
    # the back end does not make up a two-point estimate where localization declined to give one
    assert detail["speed_mps"] is None and detail["heading_deg"] is None
    env.publish(
        localized(
            4,
            source=FixSource.TRACK,
            object_id=track_id,
            camera=FRAME.camera,
            capture_time=T0 + timedelta(seconds=8),
            position=GeoPosition(lat=37.9004, lon=23.6, alt_m=5.0),
            speed_mps=5.5,
            heading_deg=2.0,
        )
    )
    detail = wait_until(lambda: (t := env.get(f"/api/v1/tracks/{track_id}").json).get("speed_mps") is not None and t)
    assert detail["speed_mps"] == 5.5 and detail["heading_deg"] == 2.0
    assert datetime.fromisoformat(detail["first_seen"]) == T0
    assert datetime.fromisoformat(detail["last_seen"]) == FRAME.capture_time
    line = env.get(f"/api/v1/tracks/{track_id}?format=geojson").json
    assert line["geometry"]["type"] == "LineString" and len(line["geometry"]["coordinates"]) == 5
    listed = env.get("/api/v1/tracks?state=tracking").json["items"]
    assert track_id in [t["track_id"] for t in listed]

    report = ObstacleReport(
        group="harbour",
        capture_time=T0,
        usvs=["usv1", "usv2"],
        obstacles=[
            Obstacle(
                obstacle_id=f"b{i}",
                position=GeoPosition(lat=37.95, lon=23.61 + 0.01 * i, alt_m=0),
                size=ObstacleSize(length_m=2, width_m=1, height_m=1),
                seen_by=["usv1"],
                confidence=0.3 + 0.3 * i,
                n_points=40,
            )
            for i in range(3)
        ],
    )
    env.publish(report)
    found = wait_until(lambda: len(env.get("/api/v1/obstacles?group=harbour").json["items"]) == 3)
    assert found
    confident = env.get("/api/v1/obstacles?group=harbour&min_confidence=0.5&format=geojson").json
    assert sorted(f["properties"]["obstacle_id"] for f in confident["features"]) == ["b1", "b2"]


def test_a_last_will_older_than_the_online_status_still_takes_the_asset_offline(env: Env) -> None:
    connected_at = datetime.now(UTC) - timedelta(seconds=5)  # the will was built when the connection opened
    online = EXAMPLES[TopicKind.ASSET_STATUS].model_copy(
        update={"id": new_id(), "asset": "cam9", "timestamp": datetime.now(UTC)}
    )
    will = online.model_copy(update={"id": new_id(), "state": Availability.OFFLINE, "timestamp": connected_at})
    env.publish(online)
    assert wait_until(lambda: env.get("/api/v1/assets/cam9").json.get("state") == "online")
    env.publish(will)
    assert wait_until(lambda: env.get("/api/v1/assets/cam9").json.get("state") == "offline")


def test_command_is_sent_audited_acknowledged_or_timed_out(env: Env) -> None:
    status = EXAMPLES[TopicKind.ASSET_STATUS].model_copy(update={"id": new_id(), "asset": "uav1"})
    env.publish(status)
    assert wait_until(lambda: env.get("/api/v1/assets/uav1").status_code == 200)
    for asset, camera in (("nosuchasset", "rgb"), ("uav1", "nosuchcamera")):
        unknown = env.post("/api/v1/commands/zoom", {"asset": asset, "camera": camera, "zoom": 4})
        assert unknown.status_code == 404 and unknown.json["error"]["code"] == "not_found", unknown.json
        assert not env.get(f"/api/v1/commands?asset={asset}").json["items"]  # refused before the audit trail
    sent = env.post("/api/v1/commands/zoom", {"asset": "uav1", "camera": "rgb", "zoom": 4})
    assert sent.status_code == 202 and sent.json["status"] == "pending" and sent.json["issued_by"] == "officer1"
    command_id = sent.json["id"]
    delivered = wait_until(lambda: [d for d in env.commands_seen if d.message.id == command_id])
    assert delivered and delivered[0].topic == topics.command("uav1", "rgb", CommandKind.ZOOM)
    assert delivered[0].message.zoom == 4 and delivered[0].message.issued_by == "officer1"
    ack = CommandAck(
        command_id=command_id,
        kind=CommandKind.ZOOM,
        asset="uav1",
        camera="rgb",
        status=AckStatus.DONE,
        handled_by="ingest",
    )
    env.publish(ack)
    done = wait_until(lambda: (c := env.get(f"/api/v1/commands/{command_id}").json)["status"] == "done" and c)
    assert done and [step["event"] for step in done["log"]] == ["issued", "ack"]
    assert done["handled_by"] == "ingest"

    lonely = env.post("/api/v1/commands/point", {"asset": "uav1", "camera": "rgb", "location": {"lat": 1, "lon": 2}})
    assert lonely.status_code == 202
    timed_out = wait_until(lambda: env.get(f"/api/v1/commands/{lonely.json['id']}").json["status"] == "timeout", 8)
    assert timed_out
    start = env.post(
        "/api/v1/commands/track/start",
        {"asset": "uav1", "camera": "rgb", "box": {"x1": 1, "y1": 2, "x2": 30, "y2": 40}, "tracker": "KCF"},
    )
    assert start.status_code == 202 and start.json["payload"]["tracker"] == "KCF"
    audit = env.get("/api/v1/commands?issued_by=officer1&kind=zoom").json["items"]
    assert command_id in [c["id"] for c in audit]

    refused = env.post("/api/v1/commands/zoom", {"asset": "uav1", "camera": "rgb", "zoom": 2}, role="viewer")
    assert refused.status_code == 403 and refused.json["error"]["code"] == "forbidden"


def _fill(rule: str) -> str:
    rule = re.sub(r"<int:[^>]+>", "1", rule.replace("<path:path>", "index.html"))
    return rule.replace("<", "").replace(">", "")


def test_every_route_needs_its_role(env: Env) -> None:
    from services.backend.app import route_specs

    specs = {(s.method, s.rule): s for s in route_specs()}
    app = env.backend.app
    checked = 0
    for rule in app.url_map.iter_rules():
        for method in sorted((rule.methods or set()) - {"HEAD", "OPTIONS"}):
            spec = specs[(method, rule.rule)]
            url = _fill(rule.rule)
            anonymous = env.client.open(url, method=method, json={})
            token = login(env.client, "viewer1", PASSWORD) if url.endswith("/logout") else env.tokens["viewer"]
            viewer = env.client.open(url, method=method, json={}, headers={"Authorization": f"Bearer {token}"})
            if spec.role is None:
                assert anonymous.status_code != 401, url
                continue
            assert anonymous.status_code == 401 and anonymous.json["error"]["code"] == "unauthorized", url
            if spec.role.value == "viewer":
                assert viewer.status_code not in (401, 403), (method, url, viewer.status_code)
            else:
                assert viewer.status_code == 403 and viewer.json["error"]["code"] == "forbidden", url
            checked += 1
    assert checked >= 20


@pytest.mark.parametrize(
    "url",
    [
        "/api/v1/events?asset[$ne]=x",
        "/api/v1/events?asset=%7B%22%24ne%22%3A1%7D",
        "/api/v1/events?min_score[$gt]=0",
        "/api/v1/events?label=%24where",
        "/api/v1/events?bbox=0,0,1",
        "/api/v1/events?cursor=eyJrIjp7IiRndCI6IiJ9fQ",
        "/api/v1/events?start=yesterday",
        "/api/v1/tracks?state[$regex]=.*",
        "/api/v1/commands?status=%7B%22%24ne%22%3Anull%7D",
    ],
)
def test_injection_in_queries_is_refused(env: Env, url: str) -> None:
    response = env.get(url)
    assert 400 <= response.status_code < 500 and response.json["error"]["code"] in ("invalid_request", "invalid_cursor")


@pytest.mark.parametrize(
    ("url", "body"),
    [
        ("/api/v1/auth/login", {"username": {"$ne": ""}, "password": {"$ne": ""}}),
        ("/api/v1/commands/zoom", {"asset": {"$gt": ""}, "camera": "rgb", "zoom": 2}),
        ("/api/v1/commands/track/stop", {"asset": "uav1", "camera": "rgb", "track_id": {"$exists": True}}),
        ("/api/v1/commands/zoom", {"asset": "uav1", "camera": "rgb", "zoom": 2, "$where": "1"}),
    ],
)
def test_injection_in_bodies_is_refused(env: Env, url: str, body: dict[str, Any]) -> None:
    response = env.post(url, body)
    assert response.status_code == 400 and response.json["error"]["code"] == "invalid_request"


def test_openapi_document_matches_the_routes(env: Env) -> None:
    from services.backend.http.openapi import openapi_path

    doc = env.client.get("/api/v1/openapi.json").json
    documented = {(method.upper(), path) for path, ops in doc["paths"].items() for method in ops}
    served = {
        (method, openapi_path(rule.rule))
        for rule in env.backend.app.url_map.iter_rules()
        for method in (rule.methods or set()) - {"HEAD", "OPTIONS"}
    }
    assert documented == served
    events = doc["paths"]["/api/v1/events"]["get"]
    assert {p["name"] for p in events["parameters"]} >= {"label", "asset", "camera", "min_score", "bbox", "cursor"}
    ref = events["responses"]["200"]["content"]["application/json"]["schema"]["$ref"].rsplit("/", 1)[-1]
    assert ref in doc["components"]["schemas"]


def test_users_tokens_and_login_limits(env: Env) -> None:
    admin = {"Authorization": f"Bearer {env.tokens['admin']}"}
    made = env.client.post(
        "/api/v1/users", json={"username": "c2-alpha", "role": "officer", "password": PASSWORD}, headers=admin
    )
    assert made.status_code == 201
    weak = env.client.post(
        "/api/v1/users", json={"username": "weak", "role": "viewer", "password": "short"}, headers=admin
    )
    assert weak.status_code == 400 and weak.json["error"]["code"] == "weak_password"
    token = env.client.post("/api/v1/tokens", json={"name": "C2 alpha", "user": "c2-alpha"}, headers=admin).json
    c2 = {"Authorization": f"Bearer {token['token']}"}
    assert env.client.get("/api/v1/auth/me", headers=c2).json["username"] == "c2-alpha"
    stored = env.mongo[env.db_name]["tokens"].find_one({"token_id": token["token_id"]})
    assert stored is not None and token["token"] not in str(stored)
    user = env.mongo[env.db_name]["users"].find_one({"_id": "c2-alpha"})
    assert user is not None and PASSWORD not in str(user) and str(user["password_hash"]).startswith("scrypt$")
    assert env.client.delete(f"/api/v1/tokens/{token['token_id']}", headers=admin).status_code == 204
    assert env.client.get("/api/v1/auth/me", headers=c2).status_code == 401
    last = env.client.patch("/api/v1/users/admin", json={"role": "viewer"}, headers=admin)
    assert last.status_code == 409 and last.json["error"]["code"] == "last_admin"

    codes = [
        env.client.post("/api/v1/auth/login", json={"username": "c2-alpha", "password": "wrong-password-x"}).status_code
        for _ in range(6)
    ]
    assert codes[:5] == [401] * 5 and codes[5] == 429
    blocked = env.client.post("/api/v1/auth/login", json={"username": "c2-alpha", "password": PASSWORD})
    assert blocked.status_code == 429 and int(blocked.headers["Retry-After"]) > 0


def test_health_metrics_and_security_headers(env: Env, tmp_path: Any) -> None:
    health = env.client.get("/health")
    assert health.status_code == 200 and health.json["status"] == "ok"
    metrics = env.client.get("/metrics").data.decode()
    assert 'inus_backend_messages_ingested_total{kind="localized"}' in metrics
    assert "inus_backend_http_request_seconds_bucket" in metrics
    headers = env.client.get("/api/v1/assets").headers
    assert "script-src 'self';" in headers["Content-Security-Policy"]
    assert "frame-ancestors 'none'" in headers["Content-Security-Policy"]
    assert headers["X-Content-Type-Options"] == "nosniff" and headers["X-Frame-Options"] == "DENY"


def test_web_workstation_is_served_without_traversal(mongo_uri: str, tmp_path: Any) -> None:
    dist = tmp_path / "dist"
    (dist / "assets").mkdir(parents=True)
    (dist / "index.html").write_text("<!doctype html><title>INUS</title>")
    (dist / "assets" / "app.js").write_text("console.log('inus')")
    (tmp_path / "secret.txt").write_text("do not serve")
    settings = make_settings(f"web_{uuid.uuid4().hex[:8]}", mongo_uri, webui_dir=dist)
    backend = Backend(settings)
    client: Any = backend.app.test_client()
    try:
        index = client.get("/")
        assert index.status_code == 200 and b"INUS" in index.data and "Content-Security-Policy" in index.headers
        assert client.get("/assets/app.js").data == b"console.log('inus')"
        assert b"INUS" in client.get("/map/focus/uav1").data
        for attempt in ("/../secret.txt", "/%2e%2e/secret.txt", "/assets/../../secret.txt", "/..%2fsecret.txt"):
            response = client.get(attempt)
            assert b"do not serve" not in response.data, attempt
        missing = client.get("/api/v1/nothing-here")
        assert missing.status_code == 404 and missing.json["error"]["code"] == "not_found"
    finally:
        backend.store.close()


def test_concurrent_publishers_all_stored(env: Env) -> None:
    camera = "burst"
    messages = [localized(i, camera=camera) for i in range(300)]

    def send(part: list[LocalizedObject]) -> None:
        for message in part:
            env.publisher.publish(topic_of(message), message)

    threads = [threading.Thread(target=send, args=(messages[k::3],)) for k in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    coll = env.mongo[env.db_name]["localized"]
    assert wait_until(lambda: coll.count_documents({"camera": camera}) == 300, 20)


def test_retention_deletes_what_is_older_than_configured(env: Env) -> None:
    from services.backend.sweeper import apply_retention

    old = localized(0, camera="old", capture_time=datetime(2001, 1, 1, tzinfo=UTC))
    recent = localized(1, camera="old", capture_time=datetime.now(UTC))
    env.publish(old)
    env.publish(recent)
    coll = env.mongo[env.db_name]["localized"]
    assert wait_until(lambda: coll.count_documents({"camera": "old"}) == 2)
    deleted = apply_retention(env.backend.store.db, {"localized": 3600})
    assert deleted["localized"] >= 1
    assert [d["_id"] for d in coll.find({"camera": "old"})] == [recent.id]


def test_service_statuses_are_kept_per_instance_and_shown_on_metrics(env: Env) -> None:
    budget = Staleness(2.0)
    now = datetime.now(UTC)
    assert budget.admit(now) and not budget.admit(now - timedelta(seconds=30))
    reporter = StatusReporter(env.tracking, budget, interval_s=60.0)  # the tracking account speaks for tracking
    newer = reporter.status()
    older = newer.model_copy(update={"id": new_id(), "timestamp": now - timedelta(seconds=10), "dropped_stale": 0})
    env.tracking.publish(topics.service_status("tracking", "itest"), newer).wait_for_publish(5)
    env.tracking.publish(topics.service_status("tracking", "itest"), older).wait_for_publish(5)

    def mine() -> dict[str, Any] | None:
        items = env.get("/api/v1/services/status").json["items"]
        return next((i for i in items if (i["service"], i["instance"]) == ("tracking", "itest")), None)

    assert wait_until(lambda: mine() is not None)
    time.sleep(0.5)  # the older status, stored after it, does not win
    item = mine()
    assert item is not None and item["dropped_stale"] == 1 and item["processed"] == 1 and item["current"]
    summary = env.get("/api/v1/services/status").json
    assert summary["dropped_stale"] >= 1 and summary["lag_s"] is not None
    metrics = env.client.get("/metrics").data.decode()
    assert 'inus_service_dropped_stale_total{instance="itest",service="tracking"} 1.0' in metrics
    assert 'inus_service_processed_total{instance="itest",service="tracking"} 1.0' in metrics
    assert env.client.get("/api/v1/services/status").status_code == 401
