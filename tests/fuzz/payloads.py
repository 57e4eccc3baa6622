"""Valid wire payloads of every topic kind and command kind, and the ways fuzz tests break them."""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import cv2
import numpy as np

from shared.contracts import topics
from shared.contracts.examples import COMMAND_EXAMPLES, EXAMPLES
from shared.contracts.frames import FrameHeader, encode_frame
from shared.contracts.registry import TOPICS
from shared.contracts.topics import CommandKind, TopicKind
from shared.contracts.usv import LidarScanHeader, encode_scan

SCAN_POINTS = 16


def jpeg(width: int, height: int, channels: int = 3) -> bytes:
    """A small real JPEG image of the given size."""
    shape = (height, width) if channels == 1 else (height, width, 3)
    image = np.random.default_rng(0).integers(0, 255, shape, dtype=np.uint8)
    ok, data = cv2.imencode(".jpg", image)
    assert ok
    return bytes(data)


def frame_header(width: int = 64, height: int = 48) -> FrameHeader:
    """The example frame header, resized to a small image."""
    header = EXAMPLES[TopicKind.FRAMES]
    assert isinstance(header, FrameHeader)
    return header.model_copy(update={"frame": header.frame.model_copy(update={"width": width, "height": height})})


def scan_header(n_points: int = SCAN_POINTS) -> LidarScanHeader:
    """The example scan header with ``n_points`` points."""
    header = EXAMPLES[TopicKind.LIDAR_SCANS]
    assert isinstance(header, LidarScanHeader)
    return header.model_copy(update={"n_points": n_points})


def scan_points(n: int = SCAN_POINTS) -> np.ndarray:
    """``n`` finite xyzi points a few metres around the sensor."""
    return np.random.default_rng(1).uniform(-20, 20, (n, 4)).astype(np.float32)


def topic_for(kind: TopicKind, command: CommandKind | None = None) -> str:
    """A concrete topic of ``kind`` (from the registry's pattern) that the example of that kind belongs on."""
    if kind is TopicKind.COMMAND:
        assert command is not None
        command_example: Any = COMMAND_EXAMPLES[command]
        return topics.command(command_example.asset, command_example.camera, command)
    example = EXAMPLES[kind]
    frame = getattr(example, "frame", None)
    values = {name: getattr(example, name, None) or getattr(frame, name, None) for name in _LEVELS}
    values = {name: value or _LEVELS[name] for name, value in values.items()}
    return TOPICS[kind].pattern.format(**values)


_LEVELS = {
    "asset": "uav1",
    "camera": "rgb",
    "sensor": "lidar",
    "group": "harbour",
    "service": "detection",
    "instance": "0",
}


def valid_payload(kind: TopicKind, command: CommandKind | None = None) -> bytes:
    """The wire bytes of the example of ``kind`` (binary kinds with a real body)."""
    if kind is TopicKind.FRAMES:
        return encode_frame(frame_header(), jpeg(64, 48))
    if kind is TopicKind.LIDAR_SCANS:
        return encode_scan(scan_header(), scan_points())
    if kind is TopicKind.COMMAND:
        assert command is not None
        return COMMAND_EXAMPLES[command].to_json()
    return EXAMPLES[kind].to_json()


def json_header(kind: TopicKind, command: CommandKind | None = None) -> dict[str, Any]:
    """The JSON document of a kind (for binary kinds: the header's)."""
    if kind is TopicKind.FRAMES:
        return json.loads(frame_header().to_json())
    if kind is TopicKind.LIDAR_SCANS:
        return json.loads(scan_header().to_json())
    return json.loads(valid_payload(kind, command))


def with_header(kind: TopicKind, document: Any) -> bytes:
    """Wire bytes of ``kind`` whose JSON (header) part is ``document`` (any JSON value), with a valid body."""
    head = json.dumps(document, allow_nan=True).encode()
    if kind is TopicKind.FRAMES:
        return b"INF1" + len(head).to_bytes(4, "big") + head + jpeg(64, 48)
    if kind is TopicKind.LIDAR_SCANS:
        return b"INL1" + len(head).to_bytes(4, "big") + head + scan_points().astype("<f4").tobytes()
    return head


def every_kind() -> list[tuple[TopicKind, CommandKind | None]]:
    """Every (topic kind, command kind) the registry knows."""
    kinds: list[tuple[TopicKind, CommandKind | None]] = [(k, None) for k in EXAMPLES]
    kinds += [(TopicKind.COMMAND, c) for c in CommandKind]
    return kinds


def leaves(document: Any, path: tuple[Any, ...] = ()) -> Iterator[tuple[tuple[Any, ...], Any]]:
    """Every (path, value) of a JSON document's scalar leaves."""
    if isinstance(document, dict):
        for key, value in document.items():
            yield from leaves(value, (*path, key))
    elif isinstance(document, list):
        for i, value in enumerate(document):
            yield from leaves(value, (*path, i))
    else:
        yield path, document


def replaced(document: Any, path: tuple[Any, ...], value: Any) -> Any:
    """A copy of ``document`` with the leaf at ``path`` set to ``value``."""
    copy = json.loads(json.dumps(document))
    target = copy
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return copy
