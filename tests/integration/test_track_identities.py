"""Track ids from camera to officer on the real broker and database: tracking (two instances, one restarted),
localization and the back end; ids unique across cameras, assets and restarts, carried unchanged, and
detections of unconfirmed tracks making no fix and no object."""

from __future__ import annotations

import re
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from bench.support.polling import wait_until
from services.backend.config import BackendSettings
from services.backend.service import Backend
from services.localization.service import LocalizationService
from services.localization.service import subscribe as subscribe_localization
from services.tracking.config import TrackingSettings
from services.tracking.service import TrackingService
from services.tracking.service import subscribe as subscribe_tracking
from shared.bus import Bus, BusSettings, Delivery
from shared.contracts import topics
from shared.contracts.detections import Detections
from tests.fixtures.mosquitto import SecuredBroker, start_secured_broker
from tests.unit.localization import loc_builders as b

ADMIN_PASSWORD = "identities-admin-pass-42"
FRAMES = 6
CAMERAS = [("uav1", "rgb"), ("uav2", "rgb")]
ID = re.compile(r"^(uav1|uav2)\.rgb\.[0-9a-z]{10}-m[0-9]+$")


@pytest.fixture(scope="module")
def broker(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SecuredBroker]:
    """A broker of this module's own (the back end's fixed share group holds no other module's sessions)."""
    server = start_secured_broker(tmp_path_factory.mktemp("identities-broker"))
    try:
        yield server
    finally:
        server.server.stop()


def creds(broker: SecuredBroker, user: str) -> BusSettings:
    c = broker.users[user]
    return BusSettings(url=broker.url, username=c.username, password=c.password, session_expiry_s=0)


class Pipeline:
    """Tracking instances, a localization worker and a back end, each on its own account."""

    def __init__(self, broker: SecuredBroker, backend: Backend, folder: Path) -> None:
        self.broker = broker
        self.backend = backend
        self.buses: list[Bus] = []
        self.folder = folder
        self.tracked: list[Detections] = []

    def bus(self, user: str, instance: str) -> Bus:
        bus = Bus(creds(self.broker, user), service=user, instance=instance, persistent=False)
        self.buses.append(bus)
        return bus

    def start(self, bus: Bus) -> Bus:
        bus.start()
        assert bus.wait_connected(10), bus.last_error
        return bus

    def tracking(self, cameras: list[str], instance: str) -> Bus:
        bus = self.bus("tracking", instance)
        # the frames were captured at T0: the services' staleness budgets read that as their present
        service = TrackingService(TrackingSettings(instance=instance, cameras=cameras), wall=b.T0.timestamp)
        subscribe_tracking(service, bus)
        return self.start(bus)

    def keep(self, delivery: Delivery) -> None:
        assert isinstance(delivery.message, Detections)
        self.tracked.append(delivery.message)

    def stop(self) -> None:
        for bus in self.buses:
            bus.stop()


@pytest.fixture
def pipeline(broker: SecuredBroker, mongo_uri: str, mongo_db_name: str, tmp_path: Path) -> Iterator[Pipeline]:
    settings = BackendSettings(
        mongo_uri=mongo_uri,
        database=mongo_db_name,
        admin_password=ADMIN_PASSWORD,
        server="werkzeug",
        instance="identities",
        ingest_batch_wait_ms=2,
        token_cache_s=0,
        event_sweep_s=0.1,
    )
    backend = Backend(settings, creds(broker, "backend")).start()
    assert backend.bus.wait_connected(10), backend.bus.last_error
    b.write_calibration(tmp_path)
    p = Pipeline(broker, backend, tmp_path)
    try:
        yield p
    finally:
        p.stop()
        backend.stop()


def frames(asset: str, start: int) -> list[Detections]:
    """``FRAMES`` frames of two still objects seen by ``asset``'s camera, from frame ``start`` on."""
    pose = b.pose()
    _, pixels = b.visible_ground_points(pose, 2)
    boxes = [b.box_at((float(px[0]), float(px[1]))) for px in pixels]
    return [
        b.detections(b.frame_ref(pose, seq=start + i, t=(start + i) * 0.2, asset=asset), boxes) for i in range(FRAMES)
    ]


def get(backend: Backend, token: str, url: str) -> list[dict[str, Any]]:
    response: Any = backend.app.test_client().get(url, headers={"Authorization": f"Bearer {token}"})
    assert response.status_code == 200, response.json
    items: list[dict[str, Any]] = response.json["items"]
    return items


def test_track_ids_are_unique_across_cameras_and_restarts_and_reach_the_officer_unchanged(
    pipeline: Pipeline,
) -> None:
    loc = pipeline.bus("localization", "id-loc")
    settings = b.settings(pipeline.folder, share_group=f"id{uuid.uuid4().hex[:6]}", detections_from="tracked")
    subscribe_localization(LocalizationService(settings, loc.publish, wall=b.T0.timestamp), loc)
    reader = pipeline.bus("localization", "id-reader")
    reader.subscribe(topics.Filters.TRACKED, pipeline.keep)
    camera_feed = pipeline.bus("detection", "id-det")
    for bus in (loc, reader, camera_feed):
        pipeline.start(bus)
    first = pipeline.tracking(["uav1/rgb"], "t0")
    pipeline.tracking(["uav2/rgb"], "t1")

    def publish(messages: list[Detections]) -> None:
        for m in messages:
            camera_feed.publish(topics.detections(m.frame.asset, m.frame.camera), m).wait_for_publish(5)

    publish([m for a, _ in CAMERAS for m in frames(a, 0)])
    expected = 2 * (FRAMES - 1) * len(CAMERAS)  # the first frame of each track is unconfirmed
    assert wait_until(lambda: sum(len(t.detections) for t in pipeline.tracked) >= expected, timeout=15)
    first.stop()  # the uav1 tracker restarts; its tracks are new ones
    pipeline.tracking(["uav1/rgb"], "t0")
    publish(frames("uav1", 100))
    expected += 2 * (FRAMES - 1)
    assert wait_until(lambda: sum(len(t.detections) for t in pipeline.tracked) >= expected, timeout=15)

    by_camera: dict[str, set[str]] = {}
    for message in pipeline.tracked:
        for d in message.detections:
            assert d.track_id is not None and ID.match(d.track_id), d.track_id
            assert d.track_id.startswith(f"{message.frame.asset}.{message.frame.camera}.")
            by_camera.setdefault(message.frame.asset, set()).add(d.track_id)
    assert len(by_camera["uav1"]) == 4 and len(by_camera["uav2"]) == 2  # two tracks, then two after the restart
    ids = by_camera["uav1"] | by_camera["uav2"]
    assert len(ids) == 6

    login: Any = pipeline.backend.app.test_client().post(
        "/api/v1/auth/login", json={"username": "admin", "password": ADMIN_PASSWORD}
    )
    token = login.json["token"]
    fixes_expected = expected

    def stored_fixes() -> list[dict[str, Any]]:
        return get(pipeline.backend, token, "/api/v1/events?limit=1000")

    assert wait_until(lambda: len(stored_fixes()) >= fixes_expected, timeout=15)
    fixes = stored_fixes()
    assert len(fixes) == fixes_expected and {f["object_id"] for f in fixes} == ids
    assert all(f["tracked"] for f in fixes)
    assert wait_until(lambda: {o["object_id"] for o in get(pipeline.backend, token, "/api/v1/objects")} == ids)
    events = get(pipeline.backend, token, "/api/v1/objects")
    assert len(events) == 6 and all(o["asset"] == o["object_id"].split(".")[0] for o in events)
    newest = max((f for f in fixes if f["object_id"] in by_camera["uav1"]), key=lambda f: f["frame_seq"])
    assert newest["frame_seq"] == 100 + FRAMES - 1
