"""Analysis frames: a bounded queue after capture, pose alignment, JPEG, and publishing with back-pressure.

Back-pressure runs from the socket back to the camera: at most ``max_pending`` frames may sit in the MQTT
client unwritten; while that window is full the publisher waits, the queue in front of it fills, and the
capture side drops the oldest queued frame (counted). A frame that cannot go out at all (broker away) is
dropped and counted too. Nothing is ever queued without bound.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Protocol

import cv2
import numpy as np

from services.ingest.alignment import AlignedPose, PoseBuffer
from services.ingest.zoom import effective_camera
from shared.contracts.frames import FrameEncoding, FrameHeader, FrameRef, PoseQuality
from shared.geometry.camera import Intrinsics

logger = logging.getLogger(__name__)

IntrinsicsFor = Callable[[int, int], Intrinsics | None]


class PublishInfo(Protocol):
    """What paho's MQTTMessageInfo offers that the window needs."""

    @property
    def rc(self) -> int: ...

    def is_published(self) -> bool: ...

    def wait_for_publish(self, timeout: float | None = None) -> None: ...


PublishFrame = Callable[[FrameHeader, bytes], PublishInfo]


@dataclass(frozen=True, slots=True)
class Captured:
    """A frame picked for analysis, with the digital zoom that was applied to it."""

    image: np.ndarray
    capture_time: datetime
    zoom: float


class DropQueue:
    """A bounded FIFO that drops its oldest item when full (counted in ``dropped``)."""

    def __init__(self, maxlen: int) -> None:
        self.maxlen = maxlen
        self.dropped = 0
        self.high_water = 0
        self._items: collections.deque[Captured] = collections.deque()
        self._cond = threading.Condition()
        self._closed = False

    def put(self, item: Captured) -> None:
        """Queue an item, dropping the oldest first if the queue is full."""
        with self._cond:
            if len(self._items) >= self.maxlen:
                self._items.popleft()
                self.dropped += 1
            self._items.append(item)
            self.high_water = max(self.high_water, len(self._items))
            self._cond.notify()

    def get(self, timeout: float) -> Captured | None:
        """The oldest item, or None after ``timeout`` or once closed."""
        with self._cond:
            if not self._items and not self._closed:
                self._cond.wait(timeout)
            return self._items.popleft() if self._items else None

    def close(self) -> None:
        """Wake the consumer for good."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def __len__(self) -> int:
        return len(self._items)


class PublishWindow:
    """At most ``max_pending`` published frames not yet written to the socket."""

    def __init__(self, max_pending: int = 2) -> None:
        self.max_pending = max_pending
        self._pending: collections.deque[PublishInfo] = collections.deque()

    def _prune(self) -> None:
        while self._pending and self._pending[0].is_published():
            self._pending.popleft()

    def wait_room(self, timeout: float) -> bool:
        """Wait until a frame may be published; False if the window is still full after ``timeout``."""
        deadline = time.monotonic() + timeout
        self._prune()
        while len(self._pending) >= self.max_pending:
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            try:
                self._pending[0].wait_for_publish(min(left, 0.05))
            except (RuntimeError, ValueError):
                self._pending.popleft()  # it will never be written (connection lost)
            self._prune()
        return True

    def add(self, info: PublishInfo) -> None:
        """Track a publish that went to the client."""
        self._pending.append(info)

    def __len__(self) -> int:
        self._prune()
        return len(self._pending)


@dataclass
class PublisherStats:
    """Counters of one camera's publisher."""

    published: int = 0
    dropped_unsent: int = 0


class AnalysisPublisher:
    """Takes frames from the queue, attaches the aligned pose, encodes JPEG and publishes them."""

    def __init__(
        self,
        *,
        asset: str,
        camera: str,
        publish: PublishFrame,
        poses: PoseBuffer | None,
        intrinsics: IntrinsicsFor,
        calibration: str | None = None,
        jpeg_quality: int = 85,
        analysis_width: int | None = None,
        queue_frames: int = 2,
        max_pending: int = 2,
        wait_s: float = 0.2,
        pose_wait_s: float = 0.0,
    ) -> None:
        self.asset = asset
        self.camera = camera
        self.queue = DropQueue(queue_frames)
        self.window = PublishWindow(max_pending)
        self.stats = PublisherStats()
        self._publish = publish
        self._poses = poses
        self._intrinsics = intrinsics
        self._calibration = calibration
        self._jpeg = [int(cv2.IMWRITE_JPEG_QUALITY), jpeg_quality]
        self._width = analysis_width
        self._wait_s = wait_s
        self._pose_wait_s = pose_wait_s
        self._seq = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"publish-{asset}-{camera}", daemon=True)

    @property
    def dropped(self) -> int:
        """Frames dropped by back-pressure so far (queue overflow and frames that could not go out)."""
        return self.queue.dropped + self.stats.dropped_unsent

    def start(self) -> None:
        """Start the publishing thread."""
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        """Stop after the frame in hand."""
        self._stop.set()
        self.queue.close()
        if self._thread.is_alive():
            self._thread.join(timeout)

    def _run(self) -> None:
        while not self._stop.is_set():
            item = self.queue.get(0.5)
            if item is None:
                continue
            try:
                self.publish(item)
            except Exception:  # a bad frame must not end the camera's publishing
                logger.exception("%s/%s: could not publish a frame", self.asset, self.camera)
                self.stats.dropped_unsent += 1

    def align(self, capture_time: datetime) -> AlignedPose:
        """The asset's pose at the capture time, waiting up to ``pose_wait_s`` after capture for telemetry
        past it (live telemetry trails the video by its period and transport delay)."""
        if self._poses is None:
            return AlignedPose(None, PoseQuality.MISSING, None)
        if self._pose_wait_s > 0:
            waited = (datetime.now(UTC) - capture_time).total_seconds()
            if waited < self._pose_wait_s:
                self._poses.wait_past(capture_time, self._pose_wait_s - waited)
        return self._poses.at(capture_time)

    def build(self, item: Captured) -> tuple[FrameHeader, bytes]:
        """The header (pose, effective field of view) and JPEG bytes of a frame."""
        image = item.image
        height, width = image.shape[:2]
        aligned = self.align(item.capture_time)
        pose = aligned.pose
        if pose is not None:
            camera = effective_camera(pose.camera, self._intrinsics(width, height), item.zoom)
            pose = pose.model_copy(update={"camera": camera})
        if self._width is not None and width > self._width:
            out_h = max(1, round(height * self._width / width))
            image = cv2.resize(image, (self._width, out_h), interpolation=cv2.INTER_AREA)
            height, width = out_h, self._width
        ok, buf = cv2.imencode(".jpg", image, self._jpeg)
        if not ok:
            raise ValueError("JPEG encoding failed")
        ref = FrameRef(
            asset=self.asset,
            camera=self.camera,
            seq=self._seq,
            capture_time=item.capture_time,
            width=width,
            height=height,
            channels=1 if image.ndim == 2 else 3,
            pose=pose,
            pose_quality=aligned.quality,
            pose_age_s=aligned.age_s,
            calibration=self._calibration,
        )
        self._seq += 1
        return FrameHeader(frame=ref, encoding=FrameEncoding.JPEG), buf.tobytes()

    def publish(self, item: Captured) -> bool:
        """Build and publish one frame; False (and counted) when it was dropped."""
        if not self.window.wait_room(self._wait_s):
            self.stats.dropped_unsent += 1
            return False
        header, jpeg = self.build(item)
        info = self._publish(header, jpeg)
        if info.rc != 0:
            self.stats.dropped_unsent += 1
            return False
        self.window.add(info)
        self.stats.published += 1
        return True
