"""Back-pressure: a bounded queue, a window of unwritten publishes, drops counted, never unbounded."""

from __future__ import annotations

import threading
import time
from datetime import timedelta

import cv2
import numpy as np

from services.ingest.alignment import PoseBuffer
from services.ingest.analysis import AnalysisPublisher, Captured, DropQueue, PublishWindow
from services.ingest.pipeline import RateGate
from shared.contracts.frames import FrameHeader, PoseQuality, decode_frame, encode_frame
from shared.geometry.camera import Intrinsics
from tests.unit.ingest.ingest_media import T0, flight, frame_image, hfov


class Info:
    """Like paho's MQTTMessageInfo: published once the socket took it."""

    def __init__(self, rc: int = 0) -> None:
        self.rc = rc
        self._done = threading.Event()

    def is_published(self) -> bool:
        return self._done.is_set()

    def wait_for_publish(self, timeout: float | None = None) -> None:
        self._done.wait(timeout)

    def written(self) -> None:
        self._done.set()


class StuckBroker:
    """Accepts publishes but writes nothing until released."""

    def __init__(self) -> None:
        self.infos: list[Info] = []
        self.messages: list[bytes] = []

    def publish(self, header: FrameHeader, image: bytes) -> Info:
        info = Info()
        self.infos.append(info)
        self.messages.append(encode_frame(header, image))
        return info

    def release(self) -> None:
        for info in self.infos:
            info.written()


def item(k: int, zoom: float = 1.0) -> Captured:
    return Captured(frame_image(k), T0 + timedelta(seconds=k * 0.1), zoom)


def test_drop_queue_drops_the_oldest_and_counts() -> None:
    queue = DropQueue(2)
    for k in range(5):
        queue.put(item(k))
    assert len(queue) == 2 and queue.dropped == 3 and queue.high_water == 2
    first = queue.get(0.0)
    assert first is not None and first.capture_time == T0 + timedelta(seconds=0.3)


def test_window_refuses_when_unwritten_frames_pile_up() -> None:
    window = PublishWindow(2)
    a, b = Info(), Info()
    window.add(a)
    assert window.wait_room(0.0)
    window.add(b)
    assert not window.wait_room(0.05)
    a.written()
    assert window.wait_room(0.0) and len(window) == 1


def test_stuck_broker_drops_frames_and_counts_them_then_recovers() -> None:
    broker = StuckBroker()
    publisher = AnalysisPublisher(
        asset="a",
        camera="c",
        publish=broker.publish,
        poses=None,
        intrinsics=lambda w, h: None,
        queue_frames=2,
        max_pending=2,
        wait_s=0.02,
    )
    publisher.start()
    try:
        for k in range(40):
            publisher.queue.put(item(k))
            assert len(publisher.queue) <= 2
            time.sleep(0.005)
        time.sleep(0.1)
        assert len(broker.infos) == 2  # only the window's worth went to the client
        assert publisher.dropped >= 30
        assert publisher.dropped + publisher.stats.published + len(publisher.queue) == 40
        broker.release()
        before = publisher.stats.published
        publisher.queue.put(item(50))
        deadline = time.monotonic() + 2
        while publisher.stats.published == before and time.monotonic() < deadline:
            time.sleep(0.01)
        assert publisher.stats.published == before + 1
    finally:
        publisher.stop()


def test_a_publish_that_fails_is_a_counted_drop() -> None:
    publisher = AnalysisPublisher(
        asset="a", camera="c", publish=lambda h, i: Info(rc=4), poses=None, intrinsics=lambda w, h: None
    )
    assert not publisher.publish(item(0))
    assert publisher.dropped == 1 and publisher.stats.published == 0


def test_header_carries_aligned_pose_and_digital_zoom_fov() -> None:
    poses = PoseBuffer()
    poses.extend(flight("a", 2.0, rate_hz=4.0))
    broker = StuckBroker()
    publisher = AnalysisPublisher(
        asset="a",
        camera="c",
        publish=broker.publish,
        poses=poses,
        intrinsics=lambda w, h: Intrinsics.from_hfov(w, h, 60.0),
        calibration="cam-a",
        analysis_width=160,
    )
    assert publisher.publish(Captured(frame_image(1), T0 + timedelta(seconds=0.3), 2.0))
    header, jpeg = decode_frame(broker.messages[0])
    ref = header.frame
    assert (ref.width, ref.height, ref.seq, ref.calibration) == (160, 120, 0, "cam-a")
    assert ref.pose_quality is PoseQuality.INTERPOLATED and abs(ref.pose_age_s - 0.05) < 1e-6  # type: ignore[operator]
    assert ref.pose is not None and ref.pose.camera is not None
    assert ref.pose.camera.zoom == 2.0 and abs(ref.pose.camera.hfov_deg - hfov(2.0, 60.0)) < 1e-6  # type: ignore[operator]
    image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert image is not None and image.shape == (120, 160, 3)


def test_rate_gate_picks_the_analysis_rate_and_restarts_on_rewind() -> None:
    gate = RateGate(5.0)
    picked = [k for k in range(60) if gate.accept(T0 + timedelta(seconds=k / 30))]
    assert len(picked) == 10 and picked[:3] == [0, 6, 12]
    assert gate.accept(T0)  # the recording looped
