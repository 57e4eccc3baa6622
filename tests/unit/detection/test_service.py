"""The detection service's wiring without a broker: queueing, staleness, batching, filters, messages."""

from __future__ import annotations

import threading
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path

import cv2
import numpy as np
import pytest

from services.detection.config import CameraDetection, DetectionSettings
from services.detection.detector import Detector, RawDetection
from services.detection.obia import ObiaDetector
from services.detection.registry import build_detector
from services.detection.service import DetectionService, PendingFrame, frame_detector_name, inside, subscribe
from shared.bus import Delivery
from shared.contracts import topics
from shared.contracts.base import Message
from shared.contracts.common import ObjectClass
from shared.contracts.detections import Detections
from shared.contracts.frames import FrameEncoding, FrameHeader, FrameRef
from tests.unit.detection.detection_onnx_builders import constant_model

NOW = 1_800_000_000.0


def thermal_frame() -> np.ndarray:
    image = np.full((240, 320), 60, np.uint8)
    image[20:40, 30:38] = 220  # a person (top left)
    image[100:140, 150:190] = 240  # a vehicle (centre)
    return image


def pending(camera: str = "cam", seq: int = 0, age_s: float = 0.1, image: np.ndarray | None = None) -> PendingFrame:
    pixels = thermal_frame() if image is None else image
    ok, png = cv2.imencode(".png", pixels)
    assert ok
    ref = FrameRef(
        asset="uav1",
        camera=camera,
        seq=seq,
        capture_time=datetime.fromtimestamp(NOW - age_s, UTC),
        width=pixels.shape[1],
        height=pixels.shape[0],
        channels=1 if pixels.ndim == 2 else 3,
    )
    return PendingFrame(FrameHeader(frame=ref, encoding=FrameEncoding.PNG), png.tobytes())


def delivery(item: PendingFrame) -> Delivery:
    topic = topics.frames(item.header.frame.asset, item.header.frame.camera)
    return Delivery(topic, topics.parse(topic), item.header, item.data, False, NOW)


class Recorder:
    """Collects what the service publishes, and the batches each detector saw."""

    def __init__(self) -> None:
        self.published: list[tuple[str, Message]] = []
        self.batches: list[tuple[str, int]] = []

    def publish(self, topic: str, message: Message) -> None:
        self.published.append((topic, message))

    def factory(self, name: str, models_dir: Path | None, threads: int | None) -> Detector:
        inner = ObiaDetector(name=name) if name in ("thermal", "obia") else build_detector(name, models_dir, threads)
        return Counting(inner, self.batches)


class Counting:
    """A detector that records the size of each batch it is given."""

    def __init__(self, inner: Detector, batches: list[tuple[str, int]]) -> None:
        self.inner, self.batches = inner, batches
        self.name, self.classes, self.score_threshold = inner.name, inner.classes, inner.score_threshold

    def detect(self, image: np.ndarray) -> list[RawDetection]:
        return self.inner.detect(image)

    def detect_batch(self, images: Sequence[np.ndarray]) -> list[list[RawDetection]]:
        self.batches.append((self.name, len(images)))
        return self.inner.detect_batch(images)


def service(settings: DetectionSettings | None = None) -> tuple[DetectionService, Recorder]:
    rec = Recorder()
    svc = DetectionService(settings or DetectionSettings(), rec.publish, factory=rec.factory, clock=lambda: NOW)
    return svc, rec


def test_frames_are_batched_across_cameras_and_the_header_passes_through() -> None:
    svc, rec = service()
    items = [pending("cam", 7), pending("ir2", 3)]
    for item in items:
        svc.on_frame(delivery(item))
    published = svc.process(svc.take(0.0))
    assert rec.batches == [("thermal", 2)]
    assert [t for t, _ in rec.published] == [topics.detections("uav1", "cam"), topics.detections("uav1", "ir2")]
    first = published[0]
    assert isinstance(first, Detections) and first.frame == items[0].header.frame
    assert first.detector == "thermal" and first.inference_ms is not None
    assert sorted(d.label for d in first.detections) == [ObjectClass.PERSON, ObjectClass.VEHICLE]
    assert Detections.from_json(first.to_json()) == first
    again = svc.process([items[0]])[0]
    assert again.id == first.id  # same frame, same detector: same id (idempotent storage)


def test_old_frames_are_skipped_and_a_full_queue_drops_the_oldest() -> None:
    svc, _ = service(DetectionSettings(queue_size=2, frames_per_camera=8, batch_size=8, max_age_s=0.5))
    for seq in range(3):
        svc.on_frame(delivery(pending(seq=seq, age_s=0.1 if seq else 2.0)))
    batch = svc.take(0.0)
    assert [p.header.frame.seq for p in batch] == [1, 2]
    assert svc.stats()["dropped"] == 1
    svc.process([pending(age_s=2.0), *batch])
    assert svc.stats()["stale"] == 1 and svc.stats()["processed"] == 2


def test_batch_size_caps_what_is_taken() -> None:
    svc, _ = service(DetectionSettings(batch_size=2, frames_per_camera=8))
    for seq in range(5):
        svc.on_frame(delivery(pending(seq=seq)))
    assert len(svc.take(0.0)) == 2 and svc.stats()["queued"] == 3


def test_a_cameras_newer_frame_supersedes_the_one_waiting_and_other_cameras_keep_theirs() -> None:
    svc, _ = service(DetectionSettings(batch_size=8))
    for seq in range(4):
        svc.on_frame(delivery(pending("cam", seq=seq)))
    svc.on_frame(delivery(pending("ir2", seq=9)))
    batch = svc.take(0.0)
    assert [(p.header.frame.camera, p.header.frame.seq) for p in batch] == [("cam", 3), ("ir2", 9)]
    assert svc.stats()["superseded"] == 3 and svc.stats()["dropped"] == 0


def test_per_camera_class_score_and_region_filters() -> None:
    settings = DetectionSettings(
        cameras={
            "uav1/people": CameraDetection(classes=[ObjectClass.PERSON]),
            "uav1/centre": CameraDetection(include=[[(0.3, 0.3), (0.8, 0.3), (0.8, 0.8), (0.3, 0.8)]]),
            "uav1/masked": CameraDetection(exclude=[[(0.0, 0.0), (0.2, 0.0), (0.2, 0.3), (0.0, 0.3)]]),
            "uav1/strict": CameraDetection(score_threshold=0.8),
        }
    )
    svc, _ = service(settings)
    out = {m.frame.camera: m for m in svc.process([pending(c) for c in ("people", "centre", "masked", "strict")])}
    assert [d.label for d in out["people"].detections] == [ObjectClass.PERSON]
    assert [d.label for d in out["centre"].detections] == [ObjectClass.VEHICLE]
    assert [d.label for d in out["masked"].detections] == [ObjectClass.VEHICLE]
    assert [round(d.score, 3) for d in out["strict"].detections] == [round((240 - 170) / 85, 3)]


def test_bad_images_and_missing_detectors_are_counted_not_fatal(tmp_path: Path) -> None:
    svc, _ = service(DetectionSettings(models_dir=tmp_path))
    broken = PendingFrame(pending().header, b"not an image")
    colour = pending("rgbcam", image=np.zeros((240, 320, 3), np.uint8))
    assert svc.process([broken, colour]) == []
    stats = svc.stats()
    assert stats["bad_image"] == 1 and stats["no_detector"] == 1  # no models/rgb_detector.onnx in tmp_path
    assert frame_detector_name(colour.header, CameraDetection()) == "rgb"
    assert frame_detector_name(colour.header, CameraDetection(detector="obia")) == "obia"


def test_onnx_detector_through_the_real_factory(tmp_path: Path) -> None:
    out = np.zeros((1, 6, 4), np.float32)
    out[0, :4, 0] = (34 * 1.2, 30 * 1.2 + 16, 8 * 1.2, 20 * 1.2)
    out[0, 4, 0] = 0.9
    constant_model(
        tmp_path / "thermal_detector.onnx",
        {"output0": out},
        ("batch", 1, 320, 384),
        {"names": "{0: 'person', 1: 'vehicle'}"},
    )
    rec = Recorder()
    svc = DetectionService(DetectionSettings(models_dir=tmp_path, threads=1), rec.publish, clock=lambda: NOW)
    (message,) = svc.process([pending()])
    (det,) = message.detections
    assert det.label == ObjectClass.PERSON and det.class_name == "person"
    assert (det.box.x1, det.box.y1, det.box.x2, det.box.y2) == pytest.approx((30, 20, 38, 40), abs=1e-3)


def test_point_in_polygon_and_worker_loop() -> None:
    square = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    assert inside(square, 0.5, 0.5) and inside(square, 1.0, 0.5) and not inside(square, 1.5, 0.5)
    svc, rec = service()
    stop = threading.Event()
    worker = threading.Thread(target=svc.run, args=(stop, 0.01))
    worker.start()
    svc.on_frame(delivery(pending()))
    for _ in range(200):
        if rec.published:
            break
        threading.Event().wait(0.01)
    stop.set()
    worker.join(2)
    assert len(rec.published) == 1 and not worker.is_alive()


def test_subscribe_uses_the_shared_frames_filter() -> None:
    calls: list[tuple[str, str | None]] = []

    class FakeBus:
        def subscribe(self, topic_filter: str, handler: object, *, share_group: str | None = None) -> None:
            calls.append((topic_filter, share_group))

    subscribe(service()[0], FakeBus())  # type: ignore[arg-type]
    assert calls == [(topics.Filters.FRAMES, "detection")]
