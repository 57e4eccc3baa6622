"""Snapshots: a small JPEG crop of each event's best-scored fix, cut from a short bounded buffer of frames."""

from __future__ import annotations

import logging
import threading
from collections import OrderedDict
from dataclasses import dataclass
from datetime import datetime

import cv2
import numpy as np

from shared.contracts.frames import FrameHeader
from shared.contracts.localization import LocalizedObject

logger = logging.getLogger(__name__)

FrameKey = tuple[str, str, int]
MARGIN = 0.15


@dataclass(frozen=True, slots=True)
class Snapshot:
    """One event's crop, with where it came from."""

    event_id: str
    object_id: str
    frame_seq: int
    score: float
    capture_time: datetime
    jpeg: bytes
    width: int
    height: int


def crop(image: bytes, fix: LocalizedObject, *, size_px: int, quality: int) -> tuple[bytes, int, int] | None:
    """The fix's box (with a margin) cut from the encoded frame, at most ``size_px`` on its long side, as JPEG."""
    frame = cv2.imdecode(np.frombuffer(image, np.uint8), cv2.IMREAD_UNCHANGED)
    if frame is None:
        return None
    h, w = frame.shape[:2]
    box = fix.box
    mx, my = box.width * MARGIN, box.height * MARGIN
    x1, y1 = max(0, int(box.x1 - mx)), max(0, int(box.y1 - my))
    x2, y2 = min(w, int(np.ceil(box.x2 + mx))), min(h, int(np.ceil(box.y2 + my)))
    if x2 - x1 < 2 or y2 - y1 < 2:
        return None
    part = frame[y1:y2, x1:x2]
    scale = min(1.0, size_px / max(part.shape[:2]))
    if scale < 1.0:
        part = cv2.resize(
            part,
            (max(1, round(part.shape[1] * scale)), max(1, round(part.shape[0] * scale))),
            interpolation=cv2.INTER_AREA,
        )
    ok, encoded = cv2.imencode(".jpg", part, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        return None
    return encoded.tobytes(), part.shape[1], part.shape[0]


class Snapshotter:
    """Pairs best fixes with their frames by (asset, camera, seq), whichever arrives first; thread-safe.

    A fix waits for its frame only while that frame may still come: once a camera's latest frame is at or
    past the fix's sequence number and the frame is not buffered (evicted, or dropped on the lossy lane),
    it never will, and the fix is not kept.
    """

    def __init__(
        self,
        *,
        max_frames: int = 64,
        max_pending: int = 1024,
        size_px: int = 160,
        quality: int = 80,
        min_gain: float = 0.02,
    ) -> None:
        self.max_frames = max_frames
        self.max_pending = max_pending
        self.size_px = size_px
        self.quality = quality
        self.min_gain = min_gain
        self._frames: OrderedDict[FrameKey, bytes] = OrderedDict()
        self._pending: OrderedDict[FrameKey, dict[str, LocalizedObject]] = OrderedDict()
        self._scores: OrderedDict[str, float] = OrderedDict()
        self._latest: OrderedDict[tuple[str, str], int] = OrderedDict()
        self._lock = threading.Lock()

    @property
    def pending(self) -> int:
        """How many frames best fixes wait for."""
        return len(self._pending)

    def frame(self, header: FrameHeader, image: bytes) -> list[Snapshot]:
        """Keep a frame; returns the snapshots of the best fixes that were waiting for it."""
        ref = header.frame
        key = (ref.asset, ref.camera, ref.seq)
        with self._lock:
            self._frames[key] = image
            while len(self._frames) > self.max_frames:
                self._frames.popitem(last=False)
            self._latest[key[:2]] = ref.seq  # the latest arrival, not the highest: a restarted camera counts anew
            self._latest.move_to_end(key[:2])
            while len(self._latest) > self.max_pending:
                self._latest.popitem(last=False)
            waiting = self._pending.pop(key, {})
        return [s for s in (self._cut(eid, fix, image) for eid, fix in waiting.items()) if s is not None]

    def want(self, best: dict[str, LocalizedObject]) -> list[Snapshot]:
        """Snapshot each event's new best fix now if its frame is buffered, else when the frame arrives."""
        ready: list[tuple[str, LocalizedObject, bytes]] = []
        with self._lock:
            for event_id, fix in best.items():
                if fix.score < self._scores.get(event_id, -1.0) + self.min_gain:
                    continue
                key = (fix.asset, fix.camera, fix.frame_seq)
                image = self._frames.get(key)
                if image is None and self._latest.get(key[:2], -1) >= fix.frame_seq:
                    continue  # its frame went by: a later best fix may still find its own
                self._scores[event_id] = fix.score
                self._scores.move_to_end(event_id)
                while len(self._scores) > 4 * self.max_pending:
                    self._scores.popitem(last=False)
                if image is not None:
                    ready.append((event_id, fix, image))
                    continue
                self._pending.setdefault(key, {})[event_id] = fix
                while len(self._pending) > self.max_pending:
                    self._pending.popitem(last=False)
        return [s for s in (self._cut(eid, fix, image) for eid, fix, image in ready) if s is not None]

    def _cut(self, event_id: str, fix: LocalizedObject, image: bytes) -> Snapshot | None:
        made = crop(image, fix, size_px=self.size_px, quality=self.quality)
        if made is None:
            logger.debug("no snapshot of %s from frame %d", event_id, fix.frame_seq)
            return None
        jpeg, w, h = made
        return Snapshot(event_id, fix.object_id, fix.frame_seq, fix.score, fix.capture_time, jpeg, w, h)
