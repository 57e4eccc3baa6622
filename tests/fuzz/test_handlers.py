"""Every service's real subscriptions on a real (unconnected) bus, fed hostile messages: garbage is refused,
counted and dead-lettered; corrupt images and point clouds never crash a handler; the service goes on."""

from __future__ import annotations

import contextlib
import functools
import json
import tempfile
from collections.abc import Callable, Iterator, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from services.detection.config import DetectionSettings
from services.detection.detector import Detector, RawDetection
from services.detection.service import DetectionService
from services.detection.service import subscribe as subscribe_detection
from services.localization.service import LocalizationService
from services.localization.service import subscribe as subscribe_localization
from services.tracking.config import TrackingSettings
from services.tracking.service import TrackingService
from services.tracking.service import subscribe as subscribe_tracking
from services.usv_fusion.config import DEFAULT_MODEL, FusionSettings
from services.usv_fusion.matcher import OnnxMatcher
from services.usv_fusion.service import FusionService
from services.usv_fusion.service import subscribe as subscribe_fusion
from shared.contracts import topics
from shared.contracts.base import Message
from shared.contracts.commands import AckStatus
from shared.contracts.common import BBox
from shared.contracts.deadletter import DeadLetter
from shared.contracts.examples import COMMAND_EXAMPLES, T0
from shared.contracts.frames import FrameHeader, encode_frame
from shared.contracts.topics import CommandKind, TopicKind
from shared.contracts.usv import encode_scan
from tests.fuzz import payloads
from tests.fuzz.harness import BusHarness
from tests.unit.localization import loc_builders as b

FUZZ = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
GARBAGE = st.binary(max_size=300) | st.builds(
    lambda d: json.dumps(d).encode(), st.dictionaries(st.text(max_size=6), st.integers(), max_size=3)
)


class FakeDetector:
    """A detector that finds one box in the middle of every image."""

    name = "fake"
    classes: tuple[str, ...] = ("person",)
    score_threshold = 0.25

    def detect(self, image: np.ndarray) -> list[RawDetection]:
        h, w = image.shape[:2]
        return [RawDetection(w / 4, h / 4, w / 2, h / 2, 0.9, 0, "person")]

    def detect_batch(self, images: Sequence[np.ndarray]) -> list[list[RawDetection]]:
        return [self.detect(i) for i in images]


def fake_factory(_name: str, _models: Path | None, _threads: int | None) -> Detector:
    return FakeDetector()


def _fresh(header: FrameHeader) -> FrameHeader:
    return header.model_copy(update={"frame": header.frame.model_copy(update={"capture_time": datetime.now(UTC)})})


@contextlib.contextmanager
def detection() -> Iterator[tuple[BusHarness, DetectionService, list[Message]]]:
    """The detection service's subscriptions on a fresh bus, with a fake detector."""
    out: list[Message] = []
    harness = BusHarness("detection")
    service = DetectionService(DetectionSettings(), lambda _t, m: out.append(m), factory=fake_factory)
    subscribe_detection(service, harness.bus)
    try:
        yield harness, service, out
    finally:
        harness.close()


@contextlib.contextmanager
def tracking() -> Iterator[tuple[BusHarness, TrackingService]]:
    """The tracking service's subscriptions on a fresh bus."""
    harness = BusHarness("tracking")
    service = TrackingService(TrackingSettings(), wall=T0.timestamp)  # the examples are captured at T0
    subscribe_tracking(service, harness.bus)
    try:
        yield harness, service
    finally:
        harness.close()


@functools.cache
def _matcher() -> OnnxMatcher:
    return OnnxMatcher(DEFAULT_MODEL)


@contextlib.contextmanager
def fusion() -> Iterator[tuple[BusHarness, FusionService]]:
    """The fusion service's subscription on a fresh bus (USVs usv1 and usv2 in group harbour)."""
    harness = BusHarness("usv_fusion")
    service = FusionService(FusionSettings(groups={"harbour": ("usv1", "usv2")}), _matcher(), wall=T0.timestamp)
    subscribe_fusion(service, harness.bus)
    try:
        yield harness, service
    finally:
        harness.close()


@contextlib.contextmanager
def localization() -> Iterator[tuple[BusHarness, LocalizationService]]:
    """The localization service's subscriptions on a fresh bus, with one calibration file."""
    with tempfile.TemporaryDirectory() as folder:
        b.write_calibration(Path(folder))
        harness = BusHarness("localization")
        service = LocalizationService(b.settings(Path(folder)), harness.bus.publish, wall=T0.timestamp)
        subscribe_localization(service, harness.bus)
        try:
            yield harness, service
        finally:
            harness.close()


def assert_refused(harness: BusHarness, topic: str, payload: bytes) -> None:
    """The rejection counted, one dead letter naming the topic and the payload's size, and the message acked."""
    mid = harness.deliver(topic, payload)
    assert harness.bus.stats()["rejected"] == 1
    [letter] = harness.dead_letters()
    assert letter.topic == topic and letter.payload_size == len(payload) and letter.reason
    assert harness.acked == [mid]


SUBSCRIBED: dict[str, tuple[Callable[[], contextlib.AbstractContextManager[tuple[Any, ...]]], list[Any]]] = {
    "detection": (detection, [TopicKind.FRAMES]),
    "tracking": (tracking, [TopicKind.FRAMES, TopicKind.DETECTIONS, (TopicKind.COMMAND, CommandKind.TRACK_START)]),
    "usv_fusion": (fusion, [TopicKind.LIDAR_SCANS]),
    "localization": (localization, [TopicKind.DETECTIONS, TopicKind.TRACKS]),
}


@pytest.mark.parametrize("name", sorted(SUBSCRIBED))
@FUZZ
@given(junk=GARBAGE, pick=st.integers(0, 2))
def test_garbage_on_every_subscription_is_counted_and_dead_lettered(name: str, junk: bytes, pick: int) -> None:
    build, kinds = SUBSCRIBED[name]
    chosen = kinds[pick % len(kinds)]
    kind, command = chosen if isinstance(chosen, tuple) else (chosen, None)
    with build() as running:
        harness: BusHarness = running[0]
        assert_refused(harness, payloads.topic_for(kind, command), junk)
        assert harness.bus.stats()["handled"] == 0


def test_a_refused_command_with_an_id_is_answered_rejected() -> None:
    document = json.loads(COMMAND_EXAMPLES[CommandKind.TRACK_START].to_json())
    document["box"] = {"x1": 10, "y1": 10, "x2": 5, "y2": 5}
    with tracking() as (harness, _):
        assert_refused(
            harness, payloads.topic_for(TopicKind.COMMAND, CommandKind.TRACK_START), json.dumps(document).encode()
        )
        [ack] = harness.acks()
    assert ack.command_id == document["id"] and ack.status is AckStatus.REJECTED and ack.handled_by == "tracking"


@FUZZ
@given(junk=st.binary(min_size=1, max_size=2000), keep=st.integers(0, 400))
def test_corrupt_jpeg_frames_are_counted_and_the_detector_goes_on(junk: bytes, keep: int) -> None:
    good = payloads.jpeg(64, 48)
    with detection() as (harness, service, out):
        harness.deliver(
            topics.frames("uav1", "rgb"), encode_frame(_fresh(payloads.frame_header()), good[:keep] + junk), 0
        )
        service.process(service.take(0.0))
        assert service.counters["bad_image"] + service.counters["processed"] == 1
        assert harness.bus.stats()["handler_errors"] == 0
        harness.deliver(topics.frames("uav1", "rgb"), encode_frame(_fresh(payloads.frame_header()), good), 0)
        published = len(out)
        service.process(service.take(0.0))
        assert len(out) == published + 1  # the next good frame is detected


def test_a_corrupt_jpeg_frame_is_dead_lettered_by_detection() -> None:
    with detection() as (harness, service, published):
        harness.deliver(topics.frames("uav1", "rgb"), encode_frame(_fresh(payloads.frame_header()), b"\xff\xd8junk"), 0)
        service.process(service.take(0.0))
        assert service.counters["bad_image"] == 1
        letters = [m for m in published if isinstance(m, DeadLetter)]
        assert len(letters) == 1 and "does not decode" in letters[0].reason


@FUZZ
@given(junk=st.binary(min_size=1, max_size=2000), keep=st.integers(0, 400))
def test_corrupt_jpeg_frames_never_break_a_running_track(junk: bytes, keep: int) -> None:
    frame_topic = topics.frames("uav1", "rgb")
    header = payloads.frame_header(160, 120)
    image = payloads.jpeg(160, 120)

    def at(seq: int) -> FrameHeader:
        return header.model_copy(update={"frame": header.frame.model_copy(update={"seq": seq})})

    with tracking() as (harness, _):
        harness.deliver(frame_topic, encode_frame(header, image), qos=0)
        start = COMMAND_EXAMPLES[CommandKind.TRACK_START].model_copy(
            update={"box": BBox(x1=40, y1=30, x2=100, y2=90), "frame_seq": header.frame.seq}
        )
        harness.deliver(topics.command("uav1", "rgb", CommandKind.TRACK_START), start.to_json())
        assert [a.status for a in harness.acks()] == [AckStatus.ACCEPTED]
        harness.deliver(frame_topic, encode_frame(at(header.frame.seq + 1), image[:keep] + junk), qos=0)
        stats = harness.bus.stats()
        # The tracker handles the frame, or refuses it through a dead letter: never a crash, never silence.
        assert stats["handled"] == 3 and len(harness.dead_letters()) == stats["handler_errors"] <= 1
        harness.deliver(frame_topic, encode_frame(at(header.frame.seq + 2), image), qos=0)
        assert harness.bus.stats()["handled"] == stats["handled"] + 1


@pytest.mark.parametrize("damage", ["nan", "inf", "zero", "huge"])
def test_corrupt_point_clouds_are_counted_and_dead_lettered(damage: str) -> None:
    points = payloads.scan_points(64)
    if damage == "nan":
        points[3, 1] = np.nan
    elif damage == "inf":
        points[-1, 0] = -np.inf
    elif damage == "zero":
        points = points[:0]
    else:
        points[:, :3] = np.float32(3e38)
    with fusion() as (harness, service):
        harness.deliver(topics.lidar_scans("usv1", "lidar"), encode_scan(payloads.scan_header(len(points)), points), 0)
        stats = harness.bus.stats()
        if damage == "huge":  # finite, absurd coordinates: accepted and waiting for the partner scan
            assert stats["handler_errors"] == 0 and stats["handled"] == 1
            return
        assert service.counters["rejected_scans"] == 1 and stats["handler_errors"] == 1
        [letter] = harness.dead_letters()
        assert "CorruptScan" in letter.reason and letter.payload_size > 0


@FUZZ
@given(data=st.data())
def test_point_clouds_with_random_values_never_crash_the_fusion(data: st.DataObject) -> None:
    n = data.draw(st.integers(0, 40))
    values = data.draw(st.lists(st.floats(width=32), min_size=n * 4, max_size=n * 4))
    points = np.asarray(values, dtype=np.float32).reshape(n, 4)
    corrupt = n == 0 or not bool(np.isfinite(points).all())
    with fusion() as (harness, service):
        for asset in ("usv1", "usv2"):
            header = payloads.scan_header(n).model_copy(update={"asset": asset})
            harness.deliver(topics.lidar_scans(asset, "lidar"), encode_scan(header, points), qos=0)
        stats = harness.bus.stats()
        assert stats["handler_errors"] == service.counters["rejected_scans"] == (2 if corrupt else 0)
        assert len(harness.dead_letters()) == stats["handler_errors"]
        assert stats["handled"] == 2  # acknowledged either way: a refused scan is not redelivered


numbers = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e7, max_value=1e7)


@FUZZ
@given(data=st.data())
def test_detections_with_extreme_valid_values_never_crash_localization(data: st.DataObject) -> None:
    document = json.loads(b.detections(b.frame_ref(b.pose()), [b.box_at((640, 500))]).to_json())
    numeric = [p for p, v in payloads.leaves(document) if isinstance(v, float)]
    for path in data.draw(st.lists(st.sampled_from(numeric), max_size=4, unique=True)):
        document = payloads.replaced(document, path, data.draw(numbers))
    with localization() as (harness, service):
        harness.deliver(topics.detections("uav1", "rgb"), json.dumps(document).encode())
        stats = harness.bus.stats()
        assert stats["handler_errors"] == 0
        assert stats["handled"] + stats["rejected"] == 1
        assert len(harness.dead_letters()) == stats["rejected"] + service.counters["dead_lettered"]
        for sent in harness.sent:
            if topics.parse(sent.topic).kind is TopicKind.LOCALIZED:
                assert all(np.isfinite(v) for _, v in payloads.leaves(json.loads(sent.payload)) if isinstance(v, float))


def test_localization_refusals_are_dead_lettered() -> None:
    message = b.detections(b.frame_ref(b.pose(), calibration="no-such-camera"), [b.box_at((640, 500))])
    with localization() as (harness, service):
        harness.deliver(topics.detections("uav1", "rgb"), message.to_json())
        assert service.counters["dead_lettered"] == 1 and harness.bus.stats()["handled"] == 1
        [letter] = harness.dead_letters()
        assert letter.service == "localization" and letter.topic == topics.detections("uav1", "rgb")
