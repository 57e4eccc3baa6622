"""Cursor-on-Target on a real broker: object events, tracks, USV obstacles and assets reach a local TAK listener
(UDP and TCP) as valid CoT, at the positions of their payloads and of what the back end stored."""

from __future__ import annotations

import queue
import socket
import threading
import uuid
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from typing import Any

import paho.mqtt.client as mqtt
import pytest
from paho.mqtt.enums import CallbackAPIVersion

from bench.support.polling import wait_until
from services.backend.config import BackendSettings
from services.backend.lifecycle.engine import Lifecycle, LifecycleSettings
from services.backend.service import Backend
from services.events.config import EventsSettings
from services.events.sender import CotSender
from services.events.service import SERVICE, CotBridge, subscribe
from shared.bus import Bus, BusSettings
from shared.contracts import topics
from shared.contracts.assets import AssetKind, AssetStatus, Availability, CameraInfo
from shared.contracts.base import Message
from shared.contracts.common import BBox, GeoPosition, ObjectClass, UtmPosition, VelocityNED
from shared.contracts.events import EventPhase, ObjectEvent
from shared.contracts.localization import FixSource, LocalizedObject, Uncertainty
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.contracts.usv import Obstacle, ObstacleReport, ObstacleSize
from tests.fixtures.mosquitto import DevBroker, SecuredBroker
from tests.unit.events.cot_schema import InvalidCot, Parsed, parse_cot

T0 = datetime(2026, 3, 1, 10, 0, 0, tzinfo=UTC)
LAT0, LON0 = 37.94, 23.64
ADMIN_PASSWORD = "cot-admin-pass-4242"
BACKEND_INSTANCE = "itest"  # the suite's one back-end instance name (it takes over the shared-group session)


class Listener:
    """A TAK-like receiver on loopback: parses and validates every message it gets."""

    def __init__(self, scheme: str) -> None:
        self.scheme = scheme
        kind = socket.SOCK_DGRAM if scheme == "udp" else socket.SOCK_STREAM
        self.sock = socket.socket(socket.AF_INET, kind)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.events: queue.Queue[Parsed] = queue.Queue()
        self.received: list[Parsed] = []
        self.invalid: list[tuple[bytes, str]] = []
        self._lock = threading.Lock()
        if scheme == "tcp":
            self.sock.listen(1)
        threading.Thread(target=self._run, daemon=True).start()

    @property
    def url(self) -> str:
        return f"{self.scheme}://127.0.0.1:{self.port}"

    def _parse(self, data: bytes) -> None:
        try:
            parsed = parse_cot(data)
        except (ET.ParseError, InvalidCot) as exc:
            with self._lock:
                self.invalid.append((data, str(exc)))
            return
        with self._lock:
            self.received.append(parsed)
        self.events.put(parsed)

    def _run(self) -> None:
        try:
            if self.scheme == "udp":
                while True:
                    self._parse(self.sock.recv(65536))
            conn, _ = self.sock.accept()
            pending = b""
            while chunk := conn.recv(65536):
                pending += chunk
                while b"</event>" in pending:
                    head, _, pending = pending.partition(b"</event>")
                    self._parse((head + b"</event>").strip())
        except OSError:
            return

    def of(self, uid: str) -> list[Parsed]:
        """Every valid message of one uid, in arrival order."""
        with self._lock:
            return [p for p in self.received if p.uid == uid]

    def latest(self, uid: str) -> Parsed | None:
        found = self.of(uid)
        return found[-1] if found else None


def fix(
    i: int, *, asset: str, camera: str, object_id: str, source: FixSource = FixSource.DETECTION, tracked: bool = True
) -> LocalizedObject:
    return LocalizedObject(
        source=source,
        object_id=object_id,
        tracked=tracked,
        asset=asset,
        camera=camera,
        frame_seq=i,
        capture_time=T0 + timedelta(seconds=i * 0.2),
        label=ObjectClass.VEHICLE,
        score=0.8,
        box=BBox(x1=1, y1=1, x2=9, y2=9),
        position=GeoPosition(lat=LAT0, lon=LON0 + i * 2e-5, alt_m=31.0),
        utm=UtmPosition(zone=34, hemisphere="N", easting=7e5, northing=4.2e6, epsg=32634),
        uncertainty=Uncertainty(ce90_m=4.2, le90_m=1.1, ellipse_major_m=2, ellipse_minor_m=1, ellipse_azimuth_deg=0),
        speed_mps=2.0 if i else None,
        heading_deg=90.0 if i else None,
    )


def status(asset: str, kind: AssetKind, state: Availability = Availability.ONLINE) -> AssetStatus:
    whep = f"http://127.0.0.1:8889/whep/{asset}/cam"
    cameras = [CameraInfo(camera="cam", width=640, height=480, whep_url=whep)] if kind is not AssetKind.USV else []
    return AssetStatus(asset=asset, kind=kind, state=state, cameras=cameras)


def sample(asset: str, i: int, lat: float, lon: float) -> Telemetry:
    return Telemetry(
        asset=asset,
        sample_time=T0 + timedelta(seconds=i),
        source=TelemetrySource.SIM,
        position=GeoPosition(lat=lat, lon=lon + i * 1e-5, alt_m=120.0),
        velocity=VelocityNED(north=3, east=4, down=0),
    )


def report(group: str, k: int, usvs: list[str]) -> ObstacleReport:
    """Two obstacles; the first drifts 1 m north per report (it keeps its CoT uid), the second stays."""
    drift = k * 1.0 / 111_000
    obstacles = [
        Obstacle(
            obstacle_id=f"{group}-{k}-{n}",
            position=GeoPosition(lat=LAT0 + 0.001 * n + drift, lon=LON0, alt_m=0.5),
            size=ObstacleSize(length_m=4 + n, width_m=2, height_m=1),
            heading_deg=10.0,
            seen_by=usvs,
            confidence=0.9,
            n_points=100,
        )
        for n in range(2)
    ]
    return ObstacleReport(group=group, capture_time=T0 + timedelta(seconds=k), usvs=usvs, obstacles=obstacles)


def publish(bus: Bus, items: list[tuple[str, Message]]) -> None:
    for topic, message in items:
        bus.publish(topic, message).wait_for_publish(5)


def clear_retained(host: str, port: int, topic_names: list[str], credentials: tuple[str, str] | None = None) -> None:
    """Remove the retained statuses a test left on a broker that the session shares."""
    client = mqtt.Client(callback_api_version=CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv5)
    if credentials is not None:
        client.username_pw_set(*credentials)
    client.connect(host, port)
    client.loop_start()
    try:
        for name in topic_names:
            client.publish(name, b"", qos=1, retain=True).wait_for_publish(5)
    finally:
        client.loop_stop()
        client.disconnect()


@pytest.fixture(params=["udp", "tcp"])
def listener(request: pytest.FixtureRequest) -> Iterator[Listener]:
    lis = Listener(request.param)
    yield lis
    lis.sock.close()


def test_object_events_reach_the_tak_listener_as_valid_cot(mqtt_dev_broker: DevBroker, listener: Listener) -> None:
    settings = EventsSettings(tak_url=listener.url, stale_s=20, min_interval_s=0, sources="events")
    sender = CotSender(settings.tak_url)
    bridge = CotBridge(
        settings, sender, wall=T0.timestamp
    )  # the fixes are captured from T0 on: staleness counts from there
    bus = Bus(BusSettings(url=mqtt_dev_broker.url), service=SERVICE, instance=f"cot-{listener.scheme}")
    publisher = Bus(BusSettings(url=mqtt_dev_broker.url), service="backend", instance="cot", persistent=False)
    subscribe(bridge, bus)
    life = Lifecycle(LifecycleSettings(update_interval_s=0.0), lambda: [])
    sent: list[ObjectEvent] = []
    with bus, publisher:
        assert bus.wait_connected(10) and publisher.wait_connected(10)  # subscribed
        for f in (fix(i, asset="uav1", camera="rgb", object_id="t5") for i in range(10)):
            life.observe(f)
            out = life.take()
            life.committed(out)
            for event in out.published:
                publisher.publish(topics.object_events(event.asset, event.camera), event).wait_for_publish(5)
                sent.append(event)
        got = [listener.events.get(timeout=10) for _ in sent]
    sender.close()
    assert not listener.invalid and bridge.failed == 0
    assert len(got) == len(sent) == 10
    assert {g.uid for g in got} == {f"INUS-{sent[0].event_id}"}
    for cot, event in zip(got, sent, strict=True):
        assert cot.type == "a-u-G-E-V" and cot.start == event.last_seen
        assert cot.lat == pytest.approx(event.position.lat, abs=1e-7)
        assert cot.lon == pytest.approx(event.position.lon, abs=1e-7)
        assert cot.ce == pytest.approx(4.2) and cot.le == pytest.approx(1.1)
    assert got[-1].speed == pytest.approx(2.0) and got[-1].course == pytest.approx(90.0)


def test_tracks_obstacles_and_assets_reach_the_listener_at_their_payload_positions(
    mqtt_dev_broker: DevBroker, listener: Listener
) -> None:
    tag = uuid.uuid4().hex[:6]
    uav, mast, usv, group = f"uav{tag}", f"mast{tag}", f"usv{tag}", f"harbour{tag}"
    settings = EventsSettings(tak_url=listener.url, min_interval_s=0.3, sources="tracks,obstacles,assets")
    sender = CotSender(settings.tak_url)
    bridge = CotBridge(settings, sender, wall=T0.timestamp).start()
    bus = Bus(BusSettings(url=mqtt_dev_broker.url), service=SERVICE, instance=f"cot2-{listener.scheme}")
    publisher = Bus(BusSettings(url=mqtt_dev_broker.url), service="ingest", instance=f"cot-{tag}", persistent=False)
    subscribe(bridge, bus)
    kinds = {uav: AssetKind.UAV, mast: AssetKind.FIXED_CAMERA, usv: AssetKind.USV}
    fixes = [fix(i, asset=uav, camera="cam", object_id="t5") for i in range(10)]
    samples = {a: [sample(a, i, LAT0 + n * 0.01, LON0) for i in range(3)] for n, a in enumerate(kinds)}
    reports = [report(group, k, [usv]) for k in range(3)]
    try:
        with bus, publisher:
            assert bus.wait_connected(10) and publisher.wait_connected(10)  # subscribed
            publish(publisher, [(topics.asset_status(a), status(a, k)) for a, k in kinds.items()])
            publish(publisher, [(topics.telemetry(a), s) for a, ss in samples.items() for s in ss])
            untracked = fix(0, asset=uav, camera="cam", object_id="0123abcd:0", tracked=False)
            publish(publisher, [(topics.localized(uav, "cam"), f) for f in [*fixes, untracked]])
            publish(publisher, [(topics.obstacles(group), r) for r in reports])
            publish(publisher, [(topics.asset_status(mast), status(mast, kinds[mast], Availability.OFFLINE))])
            track_uid = f"INUS-track-{uav}-cam-detection-t5"
            obstacle_uids = [f"INUS-obstacle-{group}-{n}" for n in range(2)]

            def complete() -> bool:
                last_fix = listener.latest(track_uid)
                mast_cot = listener.latest(f"INUS-asset-{mast}")
                done = [listener.latest(u) for u in obstacle_uids]
                return (
                    last_fix is not None
                    and last_fix.start == fixes[-1].capture_time
                    and mast_cot is not None
                    and mast_cot.stale == mast_cot.start
                    and all(d is not None and d.start == reports[-1].capture_time for d in done)
                )

            assert wait_until(complete, 10), [p.uid for p in listener.received]
            bridge.stop()
    finally:
        sender.close()
        clear_retained(mqtt_dev_broker.host, mqtt_dev_broker.port, [topics.asset_status(a) for a in kinds])
    assert not listener.invalid and bridge.failed == 0
    track = listener.of(track_uid)
    assert 2 <= len(track) < len(fixes), "rate-limited per uid, the newest fix last"
    assert track[-1].lon == pytest.approx(fixes[-1].position.lon, abs=1e-7) and track[-1].type == "a-u-G-E-V"
    assert track[-1].ce == pytest.approx(4.2) and track[-1].speed == pytest.approx(2.0)
    assert track[-1].video_url == f"http://127.0.0.1:8889/whep/{uav}/cam"
    assert not [p for p in listener.received if "0123abcd" in p.uid], "an untracked detection is not a track"
    for n, uid in enumerate(obstacle_uids):
        cot = listener.latest(uid)
        assert cot is not None and cot.type == "a-u-S"
        position = reports[-1].obstacles[n].position
        assert cot.lat == pytest.approx(position.lat, abs=1e-7) and cot.lon == pytest.approx(position.lon, abs=1e-7)
        size = cot.detail("__obstacle")
        assert size is not None and float(size.get("length", "0")) == 4 + n
    types = {uav: "a-u-A-M-F-Q", mast: "a-u-G-E-S", usv: "a-u-S-X"}
    for asset, ss in samples.items():
        cot = listener.latest(f"INUS-asset-{asset}")
        assert cot is not None and cot.type == types[asset] and cot.callsign == asset
        assert cot.lat == pytest.approx(ss[-1].position.lat, abs=1e-7)
        assert cot.lon == pytest.approx(ss[-1].position.lon, abs=1e-7)
    uav_cot = listener.latest(f"INUS-asset-{uav}")
    assert (
        uav_cot is not None and uav_cot.speed == pytest.approx(5.0) and uav_cot.course == pytest.approx(53.1, abs=0.05)
    )
    assert uav_cot.stale - uav_cot.start == timedelta(seconds=settings.asset_stale_s)


def _creds(broker: SecuredBroker, user: str) -> BusSettings:
    c = broker.users[user]
    return BusSettings(url=broker.url, username=c.username, password=c.password)


def test_cot_positions_match_the_back_end_store(mqtt_broker: SecuredBroker, mongo_uri: str) -> None:
    """The bridge logs in as the bridge account ``events``; what TAK gets is what the system of record holds."""
    tag = uuid.uuid4().hex[:6]
    uav, usv, group, camera = f"uav{tag}", f"usv{tag}", f"harbour{tag}", "rgb"
    backend = Backend(
        BackendSettings(
            mongo_uri=mongo_uri,
            database=f"cot_{tag}",
            admin_password=ADMIN_PASSWORD,
            server="werkzeug",
            instance=BACKEND_INSTANCE,
            ingest_batch_wait_ms=2,
            event_end_after_s=1.0,
            event_update_interval_s=0.5,
            event_sweep_s=0.1,
        ),
        _creds(mqtt_broker, "backend"),
    ).start()
    listener = Listener("tcp")
    sender = CotSender(listener.url)
    bridge = CotBridge(EventsSettings(tak_url=listener.url, min_interval_s=0.2), sender, wall=T0.timestamp).start()
    bus = Bus(_creds(mqtt_broker, "events"), service=SERVICE, instance=f"store-{tag}", persistent=False)
    subscribe(bridge, bus)
    publishers = {
        name: Bus(_creds(mqtt_broker, name), service=name, instance=f"cot-{tag}", persistent=False)
        for name in ("ingest", "localization", "usv_fusion")
    }
    mot = [fix(i, asset=uav, camera=camera, object_id=f"m{tag}") for i in range(15)]
    sot = [fix(i, asset=uav, camera=camera, object_id=f"s{tag}", source=FixSource.TRACK) for i in range(15)]
    samples = [sample(uav, i, LAT0, LON0) for i in range(4)]
    reports = [report(group, k, [usv]) for k in range(2)]
    db = backend.store.db
    try:
        with bus:
            for p in publishers.values():
                p.start()
            assert bus.wait_connected(10), bus.last_error
            assert all(p.wait_connected(10) for p in publishers.values())
            assert backend.bus.wait_connected(10), backend.bus.last_error  # subscribed
            publish(publishers["ingest"], [(topics.asset_status(uav), status(uav, AssetKind.UAV))])
            publish(publishers["ingest"], [(topics.telemetry(uav), s) for s in samples])
            publish(publishers["localization"], [(topics.localized(uav, camera), f) for f in (*mot, *sot)])
            publish(publishers["usv_fusion"], [(topics.obstacles(group), r) for r in reports])

            def stored() -> dict[str, Any] | None:
                event = db["object_events"].find_one({"object_id": f"m{tag}", "phase": EventPhase.END.value})
                track = db["tracks"].find_one({"_id": f"s{tag}"})
                asset = db["assets"].find_one({"_id": uav})
                obstacles = list(db["obstacles"].find({"report_id": reports[-1].id}))
                if event is None or track is None or asset is None or "telemetry" not in asset or len(obstacles) < 2:
                    return None
                return {"event": event, "track": track, "asset": asset, "obstacles": obstacles}

            store = wait_until(stored, 15)
            assert store, "the back end stored the event, the track, the asset and the obstacles"
            event_uid = f"INUS-{store['event']['_id']}"
            wanted = {
                event_uid: lambda p: p.stale == p.start,  # the ended event
                f"INUS-track-{uav}-{camera}-track-s{tag}": lambda p: p.start == sot[-1].capture_time,
                f"INUS-asset-{uav}": lambda p: p.start == samples[-1].sample_time,
            }

            def arrived() -> bool:
                return all((p := listener.latest(uid)) is not None and ok(p) for uid, ok in wanted.items())

            assert wait_until(arrived, 10), sorted({p.uid for p in listener.received})
            bridge.stop()
    finally:
        sender.close()
        for p in publishers.values():
            p.stop()
        backend.store.client.drop_database(f"cot_{tag}")
        backend.stop()
        listener.sock.close()
        clear_retained(mqtt_broker.host, mqtt_broker.port, [topics.asset_status(uav)], _login(mqtt_broker, "ingest"))
    assert not listener.invalid and bridge.failed == 0
    pairs = [
        (listener.latest(event_uid), store["event"]["position"]),
        (listener.latest(f"INUS-track-{uav}-{camera}-track-s{tag}"), store["track"]["position"]),
        (listener.latest(f"INUS-asset-{uav}"), store["asset"]["telemetry"]["position"]),
    ]
    for cot, position in pairs:
        assert cot is not None
        assert cot.lat == pytest.approx(position["lat"], abs=1e-7) and cot.lon == pytest.approx(
            position["lon"], abs=1e-7
        )
    ended = listener.latest(event_uid)
    assert ended is not None and ended.ce == pytest.approx(store["event"]["ce90_m"], abs=0.05)
    obstacle_cots = [p for p in listener.received if p.uid.startswith(f"INUS-obstacle-{group}-")]
    newest = {p.uid: p for p in obstacle_cots if p.start == reports[-1].capture_time}
    stored_positions = sorted((d["position"]["lat"], d["position"]["lon"]) for d in store["obstacles"])
    sent_positions = sorted((p.lat, p.lon) for p in newest.values())
    assert len(newest) == 2
    for (lat, lon), (stored_lat, stored_lon) in zip(sent_positions, stored_positions, strict=True):
        assert lat == pytest.approx(stored_lat, abs=1e-7) and lon == pytest.approx(stored_lon, abs=1e-7)
    assert {p.uid for p in obstacle_cots} == set(newest), "the drifting obstacle kept its uid"


def _login(broker: SecuredBroker, user: str) -> tuple[str, str]:
    c = broker.users[user]
    return c.username, c.password
