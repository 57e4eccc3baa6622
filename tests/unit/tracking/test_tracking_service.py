"""The service's handlers: commands acknowledged, frames turned into track updates, partitions honoured."""

from __future__ import annotations

import re
from collections.abc import Callable
from datetime import UTC, datetime, timedelta
from typing import cast

import cv2
import paho.mqtt.client as mqtt
import pytest
from pydantic import ValidationError

from evaluation.tracking import synthetic
from services.tracking.config import TrackingSettings
from services.tracking.service import TrackingService, subscribe
from shared.bus import Bus, Delivery
from shared.contracts import topics
from shared.contracts.base import Message
from shared.contracts.commands import AckStatus, CommandAck, TrackStartCommand, TrackStopCommand
from shared.contracts.common import BBox, ObjectClass
from shared.contracts.detections import Detection, Detections
from shared.contracts.frames import FrameHeader, FrameRef
from shared.contracts.topics import CommandKind
from shared.contracts.tracks import TrackerKind, TrackState, TrackUpdate

SCENE = synthetic.render([synthetic.MovingObject("vehicle", (30, 24), (25, 40), (2.0, 0.5), hue=110)], n_frames=12)
EMPTY = synthetic.render([], n_frames=12)


def _frame(t: int, camera: str = "rgb", empty: bool = False) -> tuple[FrameHeader, bytes]:
    ref = FrameRef(asset="uav1", camera=camera, seq=t, capture_time=datetime.now(UTC), width=160, height=120)
    ok, jpeg = cv2.imencode(".jpg", (EMPTY if empty else SCENE).frames[t], [cv2.IMWRITE_JPEG_QUALITY, 95])
    assert ok
    return FrameHeader(frame=ref), jpeg.tobytes()


def _bbox(t: int) -> BBox:
    x, y, w, h = SCENE.boxes[1][t] or (0, 0, 0, 0)
    return BBox(x1=x, y1=y, x2=x + w, y2=y + h)


def _start(box: BBox, camera: str = "rgb", **extra: object) -> TrackStartCommand:
    return TrackStartCommand(
        asset="uav1", camera=camera, issued_by="officer", box=box, label=ObjectClass.VEHICLE, **extra
    )


def test_start_follow_and_stop_publish_acks_and_track_updates() -> None:
    service = TrackingService(TrackingSettings())
    assert service.handle_frame(*_frame(0)) == []
    command = _start(_bbox(0), tracker=TrackerKind.KCF, frame_seq=0)
    (ack_topic, ack), (track_topic, started) = service.handle_start(command)
    assert ack_topic == topics.command_ack("uav1", "rgb") and track_topic == topics.tracks("uav1", "rgb")
    assert isinstance(ack, CommandAck) and ack.status is AckStatus.ACCEPTED and ack.command_id == command.id
    assert isinstance(started, TrackUpdate) and started.state is TrackState.STARTED
    assert started.track_id == ack.track_id and started.command_id == command.id
    assert started.tracker is TrackerKind.KCF and started.label is ObjectClass.VEHICLE
    for t in range(1, 6):
        [(_, update)] = service.handle_frame(*_frame(t))
        assert isinstance(update, TrackUpdate) and update.state is TrackState.TRACKING
        assert update.frame.seq == t and update.box is not None
        assert abs(update.box.x1 - _bbox(t).x1) < 6
    stop = TrackStopCommand(asset="uav1", camera="rgb", issued_by="officer", track_id=started.track_id)
    (_, done), (_, stopped) = service.handle_stop(stop)
    assert isinstance(done, CommandAck) and done.status is AckStatus.DONE
    assert isinstance(stopped, TrackUpdate) and stopped.state is TrackState.STOPPED and stopped.box is None
    assert service.handle_frame(*_frame(6)) == []
    [(_, again)] = service.handle_stop(stop)
    assert isinstance(again, CommandAck) and again.status is AckStatus.REJECTED
    assert service.by_issuer == {"officer": 3}  # every command handled is counted by the issuer it names


@pytest.mark.parametrize(
    ("command", "words"),
    [
        (_start(BBox(x1=150, y1=10, x2=200, y2=40)), "outside"),
        (_start(BBox(x1=10, y1=10, x2=12, y2=12)), "smaller"),
        (_start(_bbox(0), camera="thermal"), "unknown camera"),
        (_start(_bbox(0), tracker=TrackerKind.VIT), "models.vit_net"),
        (_start(_bbox(0), frame_seq=1234), "not among the recent frames"),
    ],
)
def test_invalid_start_is_rejected_with_the_reason_and_nothing_changes(command: TrackStartCommand, words: str) -> None:
    service = TrackingService(TrackingSettings())
    service.handle_frame(*_frame(0))
    [(_, ack)] = service.handle_start(command)
    assert isinstance(ack, CommandAck) and ack.status is AckStatus.REJECTED
    assert words in (ack.reason or "")
    assert service.single.tracks() == []
    assert service.handle_frame(*_frame(1)) == []


def test_lost_track_is_reacquired_from_published_detections() -> None:
    service = TrackingService(TrackingSettings())
    service.handle_frame(*_frame(0))
    service.handle_start(_start(_bbox(0), tracker=TrackerKind.KCF))
    states = [service.handle_frame(*_frame(t, empty=3 <= t < 6))[0][1] for t in range(1, 8)]
    assert TrackState.LOST in [getattr(s, "state", None) for s in states]
    ref = FrameRef(asset="uav1", camera="rgb", seq=7, capture_time=datetime.now(UTC), width=160, height=120)
    seen = Detections(
        frame=ref,
        detector="test",
        detections=[Detection(box=_bbox(7), label=ObjectClass.VEHICLE, score=0.9)],
    )
    [(_, update)] = service.handle_detections(seen)  # the detection's own MOT track is not confirmed yet
    assert isinstance(update, TrackUpdate) and update.state is TrackState.REACQUIRED


def _two(t: int, camera: str = "rgb", asset: str = "uav1") -> Detections:
    ref = FrameRef(asset=asset, camera=camera, seq=t, capture_time=datetime.now(UTC), width=160, height=120)
    return Detections(
        frame=ref,
        detector="test",
        detections=[
            Detection(box=_bbox(t), label=ObjectClass.VEHICLE, score=0.9),
            Detection(box=BBox(x1=120, y1=10, x2=140, y2=30), label=ObjectClass.PERSON, score=0.8),
        ],
    )


def test_detections_get_track_ids_that_stay_the_same_while_in_view() -> None:
    service = TrackingService(TrackingSettings())
    assert service.handle_detections(_two(0)) == []  # unconfirmed: no id, nothing published
    ids = []
    for t in range(1, 6):
        message = _two(t)
        [(topic, tracked)] = service.handle_detections(message)
        assert topic == topics.tracked("uav1", "rgb") and isinstance(tracked, Detections)
        assert tracked.id == f"{message.id}:mot" and len(tracked.detections) == 2
        ids.append([d.track_id for d in tracked.detections])
    assert all(row == ids[0] for row in ids) and None not in ids[0] and ids[0][0] != ids[0][1]
    assert all(i is not None and re.fullmatch(r"uav1\.rgb\.[0-9a-z]{10}-m[12]", i) for i in ids[0])


@pytest.mark.parametrize("confirm_hits", [1, 3, 5])
def test_a_detection_is_published_only_once_its_track_is_as_old_as_configured(confirm_hits: int) -> None:
    service = TrackingService(TrackingSettings(mot={"confirm_hits": confirm_hits}))
    published = [service.handle_detections(_two(t)) for t in range(6)]
    assert [bool(p) for p in published] == [t + 1 >= confirm_hits for t in range(6)]


def test_a_track_lost_for_a_few_frames_keeps_its_id() -> None:
    service = TrackingService(TrackingSettings(mot={"max_lost_frames": 5, "ego_motion": {"enabled": False}}))
    before = [service.handle_detections(_two(t)) for t in range(3)][-1]
    for t in range(3, 7):  # four frames without detections: the tracks are lost
        ref = FrameRef(asset="uav1", camera="rgb", seq=t, capture_time=datetime.now(UTC), width=160, height=120)
        assert service.handle_detections(Detections(frame=ref, detector="test")) == []
    [(_, again)] = service.handle_detections(_two(3))  # seen again where they were lost
    [(_, first)] = before
    assert isinstance(first, Detections) and isinstance(again, Detections)
    assert [d.track_id for d in again.detections] == [d.track_id for d in first.detections]


def test_track_ids_differ_between_cameras_assets_restarts_and_instances() -> None:
    def first_ids(service: TrackingService, asset: str, camera: str) -> set[str | None]:
        for t in range(3):
            out = service.handle_detections(_two(t, camera=camera, asset=asset))
        [(_, tracked)] = out
        assert isinstance(tracked, Detections)
        return {d.track_id for d in tracked.detections}

    services = [TrackingService(TrackingSettings(instance=str(i))) for i in range(3)]  # restarts or workers
    seen = [first_ids(s, a, c) for s in services for a, c in [("uav1", "rgb"), ("mast1", "rgb"), ("uav1", "ir")]]
    every = [i for ids in seen for i in ids]
    assert None not in every and len(set(every)) == len(every) == 18


def test_detections_of_an_earlier_frame_than_the_last_are_left() -> None:
    t0 = datetime(2026, 1, 1, tzinfo=UTC)
    service = TrackingService(TrackingSettings(mot={"confirm_hits": 1}), wall=t0.timestamp)  # each frame publishes

    def detections(seq: int, seconds: float) -> Detections:
        ref = FrameRef(
            asset="uav1", camera="rgb", seq=seq, capture_time=t0 + timedelta(seconds=seconds), width=160, height=120
        )
        box = Detection(box=_bbox(seq), label=ObjectClass.VEHICLE, score=0.9)
        return Detections(frame=ref, detector="test", detections=[box])

    assert service.handle_detections(detections(2, 0.4))
    late, again = detections(1, 0.2), detections(2, 0.4)
    assert service.handle_detections(late) == [] and service.handle_detections(again) == []
    assert service.late_detections == 2
    assert service.handle_detections(detections(0, 9.0))  # a camera that restarted counts from 0 again, later


def test_an_instance_only_serves_its_cameras() -> None:
    mine = TrackingSettings(cameras=["uav1/rgb"])
    assert mine.serves("uav1", "rgb") and not mine.serves("uav1", "thermal")
    service = TrackingService(mine)
    service.handle_frame(*_frame(0, camera="thermal"))
    assert service.handle_start(_start(_bbox(0), camera="thermal")) == []
    owners = [
        [TrackingSettings(partitions=3, partition=p).serves("uav1", f"cam{i}") for p in range(3)].count(True)
        for i in range(20)
    ]
    assert owners == [1] * 20, "each camera belongs to exactly one partition"


def test_settings_refuse_contradictions() -> None:
    with pytest.raises(ValidationError, match="below partitions"):
        TrackingSettings(partitions=2, partition=2)
    with pytest.raises(ValidationError, match="asset/camera"):
        TrackingSettings(cameras=["rgb"])
    with pytest.raises(ValidationError, match="not both"):
        TrackingSettings(cameras=["uav1/rgb"], partitions=2)


def test_model_paths_come_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("INUS_TRACKING_MODELS__VIT_NET", "/models/vit.onnx")
    monkeypatch.setenv("INUS_TRACKING_SINGLE__MAX_TRACKS_PER_CAMERA", "4")
    settings = TrackingSettings()
    assert str(settings.models.vit_net) == "/models/vit.onnx"
    assert settings.single.max_tracks_per_camera == 4


class _RecordingBus:
    """Stands in for shared.bus.Bus: records subscriptions and publications."""

    def __init__(self) -> None:
        self.handlers: dict[str, Callable[[Delivery], None]] = {}
        self.published: list[tuple[str, object]] = []

    def subscribe(self, topic_filter: str, handler: Callable[[Delivery], None]) -> None:
        self.handlers[topic_filter] = handler

    def publish(self, topic: str, message: object) -> None:
        self.published.append((topic, message))


def _deliver(bus: _RecordingBus, topic: str, message: Message, data: bytes | None = None) -> None:
    matches = [h for f, h in bus.handlers.items() if mqtt.topic_matches_sub(f, topic)]
    assert len(matches) == 1
    matches[0](Delivery(topic, topics.parse(topic), message, data, False, 0.0))


@pytest.mark.parametrize("cameras", [[], ["uav1/rgb"]])
def test_bus_wiring_routes_frames_and_commands_and_publishes_the_answers(cameras: list[str]) -> None:
    bus = _RecordingBus()
    subscribe(TrackingService(TrackingSettings(cameras=cameras)), cast(Bus, bus))
    assert len(bus.handlers) == 4
    header, jpeg = _frame(0)
    _deliver(bus, topics.frames("uav1", "rgb"), header, jpeg)
    command = _start(_bbox(0), tracker=TrackerKind.MOSSE)
    _deliver(bus, topics.command("uav1", "rgb", CommandKind.TRACK_START), command)
    header, jpeg = _frame(1)
    _deliver(bus, topics.frames("uav1", "rgb"), header, jpeg)
    kinds = [(topic.rsplit("/", 1)[-1], type(message).__name__) for topic, message in bus.published]
    assert kinds == [("acks", "CommandAck"), ("tracks", "TrackUpdate"), ("tracks", "TrackUpdate")]
