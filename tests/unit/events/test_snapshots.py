"""Snapshots: the best fix is paired with its frame whichever arrives first, and cut to a small JPEG."""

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


def frame(seq: int) -> tuple[FrameHeader, bytes]:
    image = np.zeros((480, 640, 3), np.uint8)
    image[100:300, 200:260] = (0, 0, 255)  # a red "person" at x 200-260, y 100-300
    ok, jpeg = cv2.imencode(".jpg", image)
    assert ok
    ref = FRAME.model_copy(update={"seq": seq, "width": 640, "height": 480, "asset": "uav1", "camera": "rgb"})
    return FrameHeader(frame=ref), jpeg.tobytes()


def fix(seq: int, score: float) -> LocalizedObject:
    base = LocalizedObject.model_validate(EXAMPLES[TopicKind.LOCALIZED].model_dump())
    return base.model_copy(
        update={
            "asset": "uav1",
            "camera": "rgb",
            "frame_seq": seq,
            "score": score,
            "box": BBox(x1=200, y1=100, x2=260, y2=300),
            "capture_time": datetime(2026, 1, 1, tzinfo=UTC),
        }
    )


def test_frame_first_then_fix_gives_a_crop_of_the_object() -> None:
    snaps = Snapshotter(size_px=100)
    assert snaps.frame(*frame(7)) == []
    [shot] = snaps.want({"e1": fix(7, 0.8)})
    assert shot.event_id == "e1" and shot.frame_seq == 7 and max(shot.width, shot.height) == 100
    crop = cv2.imdecode(np.frombuffer(shot.jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert crop is not None
    assert crop.shape[:2] == (shot.height, shot.width) and shot.height > shot.width  # tall, like the box
    b, g, r = crop[shot.height // 2, shot.width // 2]
    assert r > 200 and g < 60 and b < 60


def test_fix_first_waits_for_its_frame_and_small_gains_are_skipped() -> None:
    snaps = Snapshotter(min_gain=0.05)
    assert snaps.want({"e1": fix(9, 0.5)}) == []
    [shot] = snaps.frame(*frame(9))
    assert shot.score == 0.5
    snaps.frame(*frame(10))
    assert snaps.want({"e1": fix(10, 0.52)}) == []  # not better enough to cut again
    assert len(snaps.want({"e1": fix(10, 0.9)})) == 1


def test_frame_buffer_is_bounded() -> None:
    snaps = Snapshotter(max_frames=3)
    for seq in range(5):
        snaps.frame(*frame(seq))
    assert snaps.want({"old": fix(0, 0.9)}) == []  # evicted: waits (bounded) instead
    assert len(snaps.want({"new": fix(4, 0.9)})) == 1
