"""Payload models: examples round-trip, unknown fields and bad values are refused, codecs are exact."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pydantic import ValidationError

from shared.contracts.base import Message
from shared.contracts.commands import COMMAND_ADAPTER, PointCommand, TrackStartCommand
from shared.contracts.common import BBox
from shared.contracts.examples import COMMAND_EXAMPLES, EXAMPLES, FRAME
from shared.contracts.frames import FrameCodecError, FrameHeader, decode_frame, encode_frame
from shared.contracts.registry import COMMAND_MODELS, TOPICS
from shared.contracts.telemetry import Telemetry
from shared.contracts.usv import LidarScanHeader, ObstacleReport, ScanCodecError, decode_scan, encode_scan

ALL_EXAMPLES: list[Message] = [*EXAMPLES.values(), *COMMAND_EXAMPLES.values()]


def test_every_topic_and_command_has_an_example() -> None:
    assert set(EXAMPLES) == set(TOPICS)
    assert set(COMMAND_EXAMPLES) == set(COMMAND_MODELS)
    for kind, message in EXAMPLES.items():
        assert isinstance(message, TOPICS[kind].model)


@pytest.mark.parametrize("message", ALL_EXAMPLES, ids=lambda m: type(m).__name__)
def test_examples_round_trip_through_json(message: Message) -> None:
    again = type(message).from_json(message.to_json())
    assert again == message
    assert again.id and again.schema_version == 1 and again.timestamp.tzinfo is not None


@pytest.mark.parametrize("message", ALL_EXAMPLES, ids=lambda m: type(m).__name__)
def test_unknown_fields_are_refused(message: Message) -> None:
    data = json.loads(message.to_json())
    data["surprise"] = 1
    with pytest.raises(ValidationError, match="surprise"):
        type(message).model_validate(data)


def test_a_newer_schema_version_is_refused() -> None:
    data = json.loads(EXAMPLES[next(iter(EXAMPLES))].to_json())
    data["schema_version"] = 2
    with pytest.raises(ValidationError, match="newer"):
        type(EXAMPLES[next(iter(EXAMPLES))]).model_validate(data)


def test_naive_timestamps_and_impossible_values_are_refused() -> None:
    data = json.loads(EXAMPLES[next(k for k in EXAMPLES if k.value == "telemetry")].to_json())
    bad_time = {**data, "sample_time": "2026-06-01T12:00:00"}
    with pytest.raises(ValidationError):
        Telemetry.model_validate(bad_time)
    bad_lat = {**data, "position": {**data["position"], "lat": 91.0}}
    with pytest.raises(ValidationError):
        Telemetry.model_validate(bad_lat)


@pytest.mark.parametrize(
    "coords", [(10, 10, 5, 20), (10, 10, 10, 20), (float("nan"), 0, 1, 1), (0, 0, float("inf"), 1)]
)
def test_degenerate_boxes_are_refused(coords: tuple[float, float, float, float]) -> None:
    x1, y1, x2, y2 = coords
    with pytest.raises(ValidationError):
        BBox(x1=x1, y1=y1, x2=x2, y2=y2)


def test_box_geometry() -> None:
    box = BBox(x1=10, y1=20, x2=30, y2=60)
    assert (box.width, box.height, box.centroid) == (20, 40, (20, 40))
    assert box.inside(30, 60) and not box.inside(29, 60)


def test_commands_are_discriminated_by_kind() -> None:
    for kind, message in COMMAND_EXAMPLES.items():
        parsed = COMMAND_ADAPTER.validate_json(message.to_json())
        assert type(parsed) is type(message) and parsed.kind == kind.value
    with pytest.raises(ValidationError):
        COMMAND_ADAPTER.validate_python({"kind": "launch", "asset": "a", "camera": "c", "issued_by": "u"})


def test_point_command_needs_exactly_one_target() -> None:
    base = {"asset": "a", "camera": "c", "issued_by": "u"}
    with pytest.raises(ValidationError, match="exactly one"):
        PointCommand.model_validate(base)
    with pytest.raises(ValidationError, match="exactly one"):
        PointCommand.model_validate({**base, "location": {"lat": 1, "lon": 2}, "pixel": {"u": 1, "v": 2}})


def test_track_start_refuses_unknown_tracker() -> None:
    data = json.loads(next(m for m in COMMAND_EXAMPLES.values() if isinstance(m, TrackStartCommand)).to_json())
    data["tracker"] = "MAGIC"
    with pytest.raises(ValidationError):
        TrackStartCommand.model_validate(data)


def test_frame_codec_round_trip_and_errors() -> None:
    header = FrameHeader(frame=FRAME)
    payload = encode_frame(header, b"\xff\xd8jpeg-bytes\xff\xd9")
    decoded, image = decode_frame(payload)
    assert decoded == header and image == b"\xff\xd8jpeg-bytes\xff\xd9"
    with pytest.raises(FrameCodecError, match="magic"):
        decode_frame(b"XXXX" + payload[4:])
    with pytest.raises(FrameCodecError, match="exceeds"):
        decode_frame(payload[:20])
    with pytest.raises(FrameCodecError, match="no image"):
        decode_frame(encode_frame(header, b""))


def test_scan_codec_round_trip_and_errors() -> None:
    example = next(m for m in EXAMPLES.values() if isinstance(m, LidarScanHeader))
    points = np.random.default_rng(1).normal(size=(50, 4)).astype(np.float32)
    header = example.model_copy(update={"n_points": 50})
    decoded, out = decode_scan(encode_scan(header, points))
    assert decoded == header and np.array_equal(out, points)
    with pytest.raises(ScanCodecError):
        encode_scan(header, points[:, :3])
    with pytest.raises(ScanCodecError, match="body"):
        decode_scan(encode_scan(header, points)[:-4])


def test_obstacle_ids_are_unique_in_a_report() -> None:
    report = next(m for m in EXAMPLES.values() if isinstance(m, ObstacleReport))
    data = json.loads(report.to_json())
    data["obstacles"] = data["obstacles"] * 2
    with pytest.raises(ValidationError, match="unique"):
        ObstacleReport.model_validate(data)
