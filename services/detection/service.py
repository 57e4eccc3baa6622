"""Wiring of the detection service: frames in (shared subscription) -> detectors -> detections out.

The bus handler only queues frames, each camera's newest (``frames_per_camera``); one worker takes what is
waiting (up to ``batch_size``), skips frames older than ``max_age_s``, decodes them, runs each detector once
over its frames (a batch across cameras), filters per camera (classes, score, regions) and publishes one
Detections message per frame, with the frame reference passed through unchanged.
"""

from __future__ import annotations

import collections
import hashlib
import logging
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from services.detection.cache import DetectorCache, DetectorFactory, FileLister
from services.detection.classes import ClassMap
from services.detection.config import CameraDetection, DetectionSettings, Polygon
from services.detection.detector import Detector, RawDetection
from services.detection.registry import build_detector, detector_files
from services.detection.slicing import SlicedDetector, SlicingConfig
from shared.bus import Bus, Delivery
from shared.contracts import topics
from shared.contracts.base import Message
from shared.contracts.common import BBox, ObjectClass
from shared.contracts.deadletter import DeadLetter
from shared.contracts.detections import Detection, Detections
from shared.contracts.frames import FrameHeader
from shared.staleness import Staleness

logger = logging.getLogger(__name__)

SERVICE = "detection"
Publish = Callable[[str, Message], Any]


@dataclass(frozen=True, slots=True)
class PendingFrame:
    """A frame waiting for the worker."""

    header: FrameHeader
    data: bytes


def _dead_letter(item: PendingFrame, reason: str) -> DeadLetter:
    """A refused frame: its header and the first bytes of its image."""
    frame = item.header.frame
    return DeadLetter.of(SERVICE, topics.frames(frame.asset, frame.camera), item.data, reason)


def inside(polygon: Polygon, x: float, y: float) -> bool:
    """Whether the point (x, y) lies inside or on ``polygon``."""
    contour = np.asarray(polygon, np.float32).reshape(-1, 1, 2)
    return cv2.pointPolygonTest(contour, (float(x), float(y)), False) >= 0


def frame_detector_name(header: FrameHeader, camera: CameraDetection) -> str:
    """The camera's configured detector, else the thermal model for one-channel frames and rgb otherwise."""
    return camera.detector or ("thermal" if header.frame.channels == 1 else "rgb")


def message_id(header: FrameHeader, detector: str) -> str:
    """A stable id per (frame, detector): publishing the same result twice stores it once."""
    f = header.frame
    key = f"{f.asset}/{f.camera}/{f.seq}/{f.capture_time.isoformat()}/{detector}"
    return hashlib.sha1(key.encode()).hexdigest()[:32]


class DetectionService:
    """Queue, batch, detect, filter, publish."""

    def __init__(
        self,
        settings: DetectionSettings,
        publish: Publish,
        *,
        factory: DetectorFactory = build_detector,
        files: FileLister = detector_files,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.settings = settings
        self._publish = publish
        self._clock = clock
        self._queue: collections.deque[PendingFrame] = collections.deque()
        self._cond = threading.Condition()
        self.detectors = DetectorCache(
            factory, files, settings.models_dir, settings.threads, settings.reload_check_s, clock
        )
        self._labels = ClassMap()
        self.staleness = Staleness(settings.max_age_s, clock)
        self.counters = {
            "received": 0,
            "dropped": 0,
            "superseded": 0,
            "stale": 0,
            "bad_image": 0,
            "no_detector": 0,
            "processed": 0,
            "published": 0,
            "batches": 0,
        }

    # --- intake (bus thread) ------------------------------------------------------------------

    def on_frame(self, delivery: Delivery) -> None:
        """Queue a frame: it supersedes its camera's oldest waiting one when that camera has
        ``frames_per_camera`` waiting (a detection late by a queue is worth less than a fresh one), and the
        oldest waiting frame is dropped when the queue is full."""
        header = delivery.message
        if not isinstance(header, FrameHeader) or not isinstance(delivery.data, bytes):
            raise TypeError(f"expected a frame on {delivery.topic}")
        camera = (header.frame.asset, header.frame.camera)
        with self._cond:
            self.counters["received"] += 1
            waiting = [i for i, p in enumerate(self._queue) if (p.header.frame.asset, p.header.frame.camera) == camera]
            if len(waiting) >= self.settings.frames_per_camera:
                del self._queue[waiting[0]]
                self.counters["superseded"] += 1
            elif len(self._queue) >= self.settings.queue_size:
                self._queue.popleft()
                self.counters["dropped"] += 1
            self._queue.append(PendingFrame(header, delivery.data))
            self._cond.notify()

    def take(self, timeout: float) -> list[PendingFrame]:
        """Up to ``batch_size`` waiting frames, oldest first (waits up to ``timeout`` for the first)."""
        with self._cond:
            if not self._queue:
                self._cond.wait(timeout)
            count = min(len(self._queue), self.settings.batch_size)
            return [self._queue.popleft() for _ in range(count)]

    # --- work (worker thread) -----------------------------------------------------------------

    def detector(self, name: str) -> Detector | None:
        """The detector called ``name``, loaded once and again when its files change; None if none loads."""
        return self.detectors.get(name)

    def process(self, batch: Sequence[PendingFrame]) -> list[Detections]:
        """Detect in a batch of frames and publish the results; returns the messages published."""
        groups: dict[tuple[str, SlicingConfig | None], list[tuple[PendingFrame, np.ndarray]]] = {}
        for item in batch:
            frame = item.header.frame
            if not self.staleness.admit(frame.capture_time):
                self.counters["stale"] += 1
                continue
            image = cv2.imdecode(np.frombuffer(item.data, np.uint8), cv2.IMREAD_ANYCOLOR)
            if image is None or image.shape[:2] != (frame.height, frame.width):
                self.counters["bad_image"] += 1
                reason = f"{frame.asset}/{frame.camera} seq {frame.seq}: image does not decode to its header's size"
                logger.warning(reason)
                self._publish(topics.dead_letter(SERVICE), _dead_letter(item, reason))
                continue
            camera = self.settings.camera(frame.asset, frame.camera)
            groups.setdefault((frame_detector_name(item.header, camera), camera.slicing), []).append((item, image))
        published = []
        for (name, slicing), members in groups.items():
            loaded = self.detector(name)
            if loaded is None:
                self.counters["no_detector"] += len(members)
                continue
            detector = loaded if slicing is None else SlicedDetector(loaded, slicing)
            started = time.perf_counter()
            results = detector.detect_batch([image for _, image in members])
            per_frame_ms = (time.perf_counter() - started) * 1000 / len(members)
            self.counters["batches"] += 1
            for (item, _), found in zip(members, results, strict=True):
                message = self._message(item.header, detector.name, found, per_frame_ms)
                self._publish(topics.detections(item.header.frame.asset, item.header.frame.camera), message)
                published.append(message)
            self.counters["processed"] += len(members)
        self.counters["published"] += len(published)
        return published

    def _message(self, header: FrameHeader, detector: str, found: list[RawDetection], ms: float) -> Detections:
        frame = header.frame
        camera = self.settings.camera(frame.asset, frame.camera)
        kept = []
        for det in found:
            label = self._label(det.label)
            if camera.classes is not None and label not in camera.classes:
                continue
            if camera.score_threshold is not None and det.score < camera.score_threshold:
                continue
            cx, cy = (det.x1 + det.x2) / 2 / frame.width, (det.y1 + det.y2) / 2 / frame.height
            if camera.include and not any(inside(p, cx, cy) for p in camera.include):
                continue
            if any(inside(p, cx, cy) for p in camera.exclude):
                continue
            box = BBox(x1=det.x1, y1=det.y1, x2=det.x2, y2=det.y2)
            kept.append(Detection(box=box, label=label, class_name=det.label[:64], score=min(max(det.score, 0.0), 1.0)))
        return Detections(
            id=message_id(header, detector), frame=frame, detector=detector, detections=kept, inference_ms=ms
        )

    def _label(self, name: str) -> ObjectClass:
        mapped = self._labels(name)
        known = {c.value: c for c in ObjectClass}
        return known.get(mapped or "", ObjectClass.UNKNOWN)

    def run(self, stop: threading.Event, poll_s: float = 0.2) -> None:
        """Work until ``stop`` is set; an error in one batch is logged and the worker goes on."""
        while not stop.is_set():
            batch = self.take(poll_s)
            if not batch:
                continue
            try:
                self.process(batch)
            except Exception:
                logger.exception("detection batch of %d frames failed", len(batch))

    def stats(self) -> dict[str, int]:
        """Counters since start."""
        with self._cond:
            return {**self.counters, **self.detectors.counters, "queued": len(self._queue)}


def subscribe(service: DetectionService, bus: Bus) -> None:
    """Subscribe the service to every camera's frames, shared with the other workers of its group."""
    bus.subscribe(topics.Filters.FRAMES, service.on_frame, share_group=service.settings.share_group)
