"""Horizontal scaling on the real broker and database: shared subscriptions split work, partitions own cameras.

- two detection workers (the real service, OBIA detector) in one share group each get part of the frames,
  and no frame is detected twice;
- two localization workers in one share group each handle part of the detections, none twice;
- two back ends on one database share the ingest: N events give N documents, redelivered ones no more;
- two tracking instances with different partitions (camera lists, or hash partitions) see only their cameras.

Every bus here is non-persistent (or its session ends at disconnect), and each test uses its own share group,
so no offline session is left in a group that another test uses.
"""

from __future__ import annotations

import threading
import time
import uuid
import zlib
from collections import Counter
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from typing import Any

import cv2
import numpy as np
import pytest
from pymongo import MongoClient

from bench.support.polling import wait_until
from services.backend.config import BackendSettings
from services.backend.service import Backend
from services.detection.config import CameraDetection, DetectionSettings
from services.detection.service import DetectionService
from services.detection.service import subscribe as subscribe_detection
from services.localization.config import LocalizationSettings
from services.localization.service import LocalizationService
from services.localization.service import subscribe as subscribe_localization
from services.tracking.config import TrackingSettings
from services.tracking.frames import Frame
from services.tracking.service import TrackingService
from services.tracking.service import subscribe as subscribe_tracking
from shared.bus import Bus, BusSettings, Delivery
from shared.contracts import topics
from shared.contracts.base import Message, new_id
from shared.contracts.detections import Detections
from shared.contracts.examples import EXAMPLES, FRAME
from shared.contracts.frames import FrameHeader, FrameRef
from shared.contracts.localization import LocalizedObject
from shared.contracts.topics import TopicKind
from tests.fixtures.mosquitto import SecuredBroker, start_secured_broker

WIDTH, HEIGHT = 160, 128


def settings_for(broker: SecuredBroker, user: str) -> BusSettings:
    creds = broker.users[user]
    # A deep frame buffer: these tests count frames, so none may be dropped by a thread that was slow to run.
    return BusSettings(
        url=broker.url, username=creds.username, password=creds.password, session_expiry_s=0, frame_buffer=1000
    )


def connected(*buses: Bus) -> None:
    assert all(bus.wait_connected(10) for bus in buses), "a bus did not connect"


def group() -> str:
    return f"scale{uuid.uuid4().hex[:10]}"


def jpeg(seed: int) -> bytes:
    """A small grey frame with a warm blob, JPEG-encoded."""
    image = np.full((HEIGHT, WIDTH), 60 + seed % 20, np.uint8)
    cv2.circle(image, (20 + (seed * 7) % 120, 30 + (seed * 5) % 70), 6, 230, -1)
    ok, data = cv2.imencode(".jpg", image)
    assert ok
    return data.tobytes()


def frame_header(asset: str, camera: str, seq: int) -> FrameHeader:
    ref = FrameRef(
        asset=asset, camera=camera, seq=seq, capture_time=datetime.now(UTC), width=WIDTH, height=HEIGHT, channels=1
    )
    return FrameHeader(frame=ref)


class Collector:
    """Every message a bus subscription delivers, thread-safe."""

    def __init__(self) -> None:
        self.items: list[Message] = []
        self._lock = threading.Lock()

    def __call__(self, delivery: Delivery) -> None:
        with self._lock:
            self.items.append(delivery.message)

    def snapshot(self) -> list[Message]:
        with self._lock:
            return list(self.items)


# --- detection and localization: shared subscriptions -------------------------------------------------------


def test_detection_workers_split_frames_and_detect_each_once(mqtt_broker: SecuredBroker) -> None:
    share = group()
    count = 40
    results = Collector()
    stop = threading.Event()
    settings = [
        DetectionSettings(
            instance=f"w{i}",
            share_group=share,
            default=CameraDetection(detector="obia"),
            max_age_s=60,
            queue_size=1000,
            frames_per_camera=1000,
        )
        for i in range(2)
    ]
    buses = [
        Bus(settings_for(mqtt_broker, "detection"), service="detection", instance=s.instance, persistent=False)
        for s in settings
    ]
    camera_bus = Bus(settings_for(mqtt_broker, "ingest"), service="ingest", instance=f"cam{share}", persistent=False)
    listener = Bus(settings_for(mqtt_broker, "backend"), service="backend", instance=f"ls{share}", persistent=False)
    workers = [DetectionService(s, bus.publish) for s, bus in zip(settings, buses, strict=True)]
    for worker, bus in zip(workers, buses, strict=True):
        subscribe_detection(worker, bus)
    listener.subscribe(topics.Filters.camera("scale", "ir", "detections"), results)
    threads = [threading.Thread(target=w.run, args=(stop,), daemon=True) for w in workers]
    try:
        for bus in (*buses, camera_bus, listener):
            bus.start()
        connected(*buses, camera_bus, listener)
        for thread in threads:
            thread.start()
        time.sleep(0.3)  # the subscriptions are made on connect; let the broker register both group members
        for seq in range(count):
            camera_bus.publish_frame(frame_header("scale", "ir", seq), jpeg(seq))
            time.sleep(0.01)
        done = wait_until(lambda: len(results.snapshot()) >= count)
    finally:
        stop.set()
        for thread in threads:
            thread.join(5)
        for bus in (*buses, camera_bus, listener):
            bus.stop()
    assert done, f"{len(results.snapshot())} of {count} frames came back: {[w.stats() for w in workers]}"
    seqs = Counter(m.frame.seq for m in results.snapshot() if isinstance(m, Detections))
    assert sorted(seqs) == list(range(count)) and max(seqs.values()) == 1, "a frame was detected twice"
    processed = [w.stats()["processed"] for w in workers]
    assert sum(processed) == count and min(processed) > 0, processed
    assert abs(processed[0] - processed[1]) <= count // 4, f"round robin should split evenly: {processed}"


def test_localization_workers_split_detections_and_handle_each_once(mqtt_broker: SecuredBroker) -> None:
    share = group()
    count = 30
    handled: list[list[str]] = [[], []]
    services: list[LocalizationService] = []
    buses: list[Bus] = []
    for i in range(2):
        service = LocalizationService(LocalizationSettings(instance=f"w{i}", share_group=share), lambda *_: None)
        real = service.handle

        def recording(topic: str, message: Message, real: Any = real, seen: list[str] = handled[i]) -> Any:
            seen.append(message.id)
            return real(topic, message)

        service.handle = recording  # type: ignore[method-assign]
        bus = Bus(
            settings_for(mqtt_broker, "localization"), service="localization", instance=f"{share}w{i}", persistent=False
        )
        subscribe_localization(service, bus)
        services.append(service)
        buses.append(bus)
    publisher = Bus(
        settings_for(mqtt_broker, "detection"), service="detection", instance=f"pub{share}", persistent=False
    )
    base = EXAMPLES[TopicKind.DETECTIONS]
    assert isinstance(base, Detections)
    messages = [
        base.model_copy(update={"id": new_id(), "frame": FRAME.model_copy(update={"camera": f"c{i % 3}", "seq": i})})
        for i in range(count)
    ]
    try:
        for bus in (*buses, publisher):
            bus.start()
        connected(*buses, publisher)
        time.sleep(0.3)
        for message in messages:
            publisher.publish(topics.detections(message.frame.asset, message.frame.camera), message).wait_for_publish(5)
        done = wait_until(lambda: len(handled[0]) + len(handled[1]) >= count)
    finally:
        for bus in (*buses, publisher):
            bus.stop()
    assert done, [len(h) for h in handled]
    every = handled[0] + handled[1]
    assert sorted(every) == sorted(m.id for m in messages), "each detection is handled by exactly one worker"
    assert min(len(h) for h in handled) > 0, [len(h) for h in handled]
    assert sum(s.stats()["received"] for s in services) == count


# --- two back ends on one database ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def own_broker(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SecuredBroker]:
    """A broker of this module's own: the "backend" share group is fixed, and other modules' back ends leave
    offline persistent sessions in it on the session broker, which would hold a share of these messages."""
    broker = start_secured_broker(tmp_path_factory.mktemp("scale-broker"))
    try:
        yield broker
    finally:
        broker.server.stop()


def localized(i: int) -> LocalizedObject:
    base = EXAMPLES[TopicKind.LOCALIZED]
    assert isinstance(base, LocalizedObject)
    t0 = datetime(2026, 3, 1, 10, 0, tzinfo=UTC)
    return base.model_copy(
        update={
            "id": new_id(),
            "timestamp": datetime.now(UTC),
            "object_id": f"obj{i % 7}",
            "camera": f"cam{i % 4}",
            "frame_seq": i,
            "capture_time": t0 + timedelta(seconds=i),
        }
    )


def test_two_backends_share_the_ingest_and_store_each_event_once(
    own_broker: SecuredBroker, mongo_uri: str, mongo_db_name: str
) -> None:
    count = 60
    backends = [
        Backend(
            BackendSettings(
                mongo_uri=mongo_uri,
                database=mongo_db_name,
                admin_password="scale-admin-pass-42",
                server="werkzeug",
                instance=f"scale{i}",
                ingest_batch_wait_ms=2,
                stream_poll_s=0.05,
            ),
            settings_for(own_broker, "backend"),
        )
        for i in range(2)
    ]
    publisher = Bus(settings_for(own_broker, "localization"), service="localization", instance="pub", persistent=False)
    client: MongoClient[dict[str, Any]] = MongoClient(mongo_uri, serverSelectionTimeoutMS=5000)
    messages = [localized(i) for i in range(count)]
    collection = client[mongo_db_name]["localized"]
    try:
        for backend in backends:
            backend.start()
        publisher.start()
        connected(publisher, *(b.bus for b in backends))
        time.sleep(0.3)
        for message in messages:
            publisher.publish(topics.localized(message.asset, message.camera), message).wait_for_publish(5)
        for message in messages[::5]:  # redelivered (a crashed consumer's unacknowledged messages come again)
            publisher.publish(topics.localized(message.asset, message.camera), message).wait_for_publish(5)
        stored = wait_until(lambda: collection.count_documents({}) >= count)
        time.sleep(0.3)  # the redelivered copies arrive after the originals; give them time to be (not) stored
        received = [b.bus.stats()["received"] for b in backends]
        docs = list(collection.find({}, {"_id": 1, "seq": 1}))
    finally:
        publisher.stop()
        for backend in backends:
            backend.stop()
        client.close()
    assert stored, f"{collection.count_documents({})} of {count} stored"
    assert sorted(d["_id"] for d in docs) == sorted(m.id for m in messages), "each event stored exactly once"
    seqs = [d["seq"] for d in docs]
    assert len(set(seqs)) == len(seqs), "two back ends must not hand out one stream sequence number twice"
    assert min(received) > 0, f"both back ends take part: {received}"


# --- tracking: each instance owns its cameras -------------------------------------------------------------------


def run_tracking(
    broker: SecuredBroker, instances: list[TrackingSettings], cameras: list[str], served: set[str]
) -> list[set[str]]:
    """Publish frames of each camera to tracking instances until the ``served`` cameras reached them; returns the
    cameras each instance processed."""
    seen: list[set[str]] = [set() for _ in instances]
    buses = []
    for i, settings in enumerate(instances):
        service = TrackingService(settings)
        real = service.single.process_frame

        def recording(camera: str, frame: Frame, real: Any = real, mine: set[str] = seen[i]) -> Any:
            mine.add(camera)
            return real(camera, frame)

        service.single.process_frame = recording  # type: ignore[method-assign]
        bus = Bus(settings_for(broker, "tracking"), service="tracking", instance=settings.instance, persistent=False)
        subscribe_tracking(service, bus)
        buses.append(bus)
    camera_bus = Bus(
        settings_for(broker, "ingest"), service="ingest", instance=f"cam{uuid.uuid4().hex[:8]}", persistent=False
    )
    try:
        for bus in (*buses, camera_bus):
            bus.start()
        connected(*buses, camera_bus)
        time.sleep(0.3)
        for seq in range(3):
            for camera in cameras:
                asset, name = camera.split("/")
                camera_bus.publish_frame(frame_header(asset, name, seq), jpeg(seq))
                time.sleep(0.005)
        wait_until(lambda: set().union(*seen) >= served, timeout=5)
        time.sleep(0.2)
    finally:
        for bus in (*buses, camera_bus):
            bus.stop()
    return seen


def test_tracking_instances_with_camera_lists_receive_only_their_cameras(mqtt_broker: SecuredBroker) -> None:
    tag = uuid.uuid4().hex[:6]
    own = [[f"uav1/a{tag}", f"uav1/b{tag}"], [f"cam2/c{tag}"]]
    instances = [TrackingSettings(instance=f"{tag}p{i}", cameras=cams) for i, cams in enumerate(own)]
    seen = run_tracking(mqtt_broker, instances, [*own[0], *own[1], f"uav1/z{tag}"], {*own[0], *own[1]})
    assert seen == [set(own[0]), set(own[1])], "a camera of nobody's list reaches no one"


def test_tracking_hash_partitions_divide_every_camera_between_the_instances(mqtt_broker: SecuredBroker) -> None:
    tag = uuid.uuid4().hex[:6]
    cameras = [f"uav1/h{tag}{i}" for i in range(8)]
    owners = [zlib.crc32(c.encode()) % 2 for c in cameras]
    if len(set(owners)) < 2:  # both partitions must get one; extend the list until they do
        cameras += [c for c in (f"cam2/h{tag}{i}" for i in range(64)) if zlib.crc32(c.encode()) % 2 != owners[0]][:1]
    instances = [TrackingSettings(instance=f"{tag}h{i}", partitions=2, partition=i) for i in range(2)]
    seen = run_tracking(mqtt_broker, instances, cameras, set(cameras))
    for partition, mine in enumerate(seen):
        assert mine == {c for c in cameras if zlib.crc32(c.encode()) % 2 == partition}
    assert seen[0].isdisjoint(seen[1]) and seen[0] | seen[1] == set(cameras)
