"""Snapshots keep a best fix waiting only for a frame that can still arrive (memory found by the soak)."""

from __future__ import annotations

from datetime import UTC, datetime

import cv2
import numpy as np

from services.backend.lifecycle.snapshots import Snapshotter
from shared.contracts.common import BBox
from shared.contracts.examples import EXAMPLES, FRAME
from shared.contracts.frames import FrameHeader
from shared.contracts.localization import LocalizedObject
from shared.contracts.topics import TopicKind


def frame(seq: int, camera: str = "rgb") -> tuple[FrameHeader, bytes]:
    image = np.zeros((120, 160, 3), np.uint8)
    image[20:80, 50:70] = 255
    ok, jpeg = cv2.imencode(".jpg", image)
    assert ok
    ref = FRAME.model_copy(update={"seq": seq, "width": 160, "height": 120, "asset": "uav1", "camera": camera})
    return FrameHeader(frame=ref), jpeg.tobytes()


def fix(seq: int, score: float = 0.8, camera: str = "rgb") -> LocalizedObject:
    base = LocalizedObject.model_validate(EXAMPLES[TopicKind.LOCALIZED].model_dump())
    return base.model_copy(
        update={
            "asset": "uav1",
            "camera": camera,
            "frame_seq": seq,
            "score": score,
            "box": BBox(x1=50, y1=20, x2=70, y2=80),
            "capture_time": datetime(2026, 1, 1, tzinfo=UTC),
        }
    )


def test_a_fix_whose_frame_went_by_is_not_kept_waiting() -> None:
    snaps = Snapshotter(max_frames=2)
    for seq in range(10):
        snaps.frame(*frame(seq))
    assert snaps.want({"late": fix(3)}) == []  # frame 3 was evicted: it will never come again
    assert snaps.want({"dropped": fix(9, camera="ir")}) == [] and snaps.pending == 1  # no ir frame yet: may come
    assert snaps.pending == 1
    [shot] = snaps.want({"late": fix(9, 0.81)})  # the same event's next best, on a buffered frame, is still cut
    assert shot.frame_seq == 9


def test_a_fix_for_a_frame_still_to_come_waits_even_after_the_camera_restarted() -> None:
    snaps = Snapshotter(max_frames=2)
    snaps.frame(*frame(500))
    snaps.frame(*frame(0))  # ingest restarted: sequence numbers start again
    assert snaps.want({"e": fix(1)}) == [] and snaps.pending == 1
    [shot] = snaps.frame(*frame(1))
    assert shot.event_id == "e" and snaps.pending == 0


def test_pending_stays_empty_under_a_stream_whose_fixes_lag_the_buffer() -> None:
    snaps = Snapshotter(max_frames=4, max_pending=1024)
    shots = 0
    for seq in range(2000):
        snaps.frame(*frame(seq))
        if seq >= 10:
            shots += len(snaps.want({f"e{seq}": fix(seq - 10)}))  # each fix arrives 10 frames late
    assert shots == 0 and snaps.pending == 0
