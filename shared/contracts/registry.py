"""What travels on each kind of topic: payload model, QoS, retain flag, and a description.

The bus, the broker ACLs, the JSON Schemas and ``docs/topics.md`` are all derived from this table.
"""

from __future__ import annotations

from dataclasses import dataclass

from shared.contracts import topics
from shared.contracts.assets import AssetStatus, ServiceAvailability, ServiceStatus
from shared.contracts.base import Message
from shared.contracts.commands import (
    CommandAck,
    PointCommand,
    TrackStartCommand,
    TrackStopCommand,
    ZoomCommand,
)
from shared.contracts.deadletter import DeadLetter
from shared.contracts.detections import Detections
from shared.contracts.events import Alert, ObjectEvent
from shared.contracts.frames import FrameHeader
from shared.contracts.localization import LocalizedObject
from shared.contracts.recordings import RecordingSegment
from shared.contracts.telemetry import Telemetry
from shared.contracts.topics import CommandKind, TopicKind
from shared.contracts.tracks import TrackUpdate
from shared.contracts.usv import LidarScanHeader, ObstacleReport


@dataclass(frozen=True, slots=True)
class TopicSpec:
    """How one kind of topic is used."""

    kind: TopicKind
    model: type[Message]
    qos: int
    retain: bool
    binary: bool
    description: str

    @property
    def pattern(self) -> str:
        """The topic with ``{named}`` levels, from the one tree (``shared.contracts.topics.TREE``)."""
        return topics.pattern(self.kind)


TOPICS: dict[TopicKind, TopicSpec] = {
    spec.kind: spec
    for spec in (
        TopicSpec(
            TopicKind.SERVICE_AVAILABILITY,
            ServiceAvailability,
            1,
            True,
            False,
            "Online/offline state of a service instance; the broker publishes the offline last will.",
        ),
        TopicSpec(
            TopicKind.SERVICE_STATUS,
            ServiceStatus,
            1,
            False,
            False,
            "Periodic counters of a service instance: messages handled, dropped as stale (older than its budget), lag.",
        ),
        TopicSpec(
            TopicKind.ASSET_STATUS,
            AssetStatus,
            1,
            True,
            False,
            "Status of an asset and its streams; the offline last will is set by the asset's connection.",
        ),
        TopicSpec(
            TopicKind.TELEMETRY,
            Telemetry,
            1,
            False,
            False,
            "Normalized telemetry samples (position, attitude, gimbal, camera).",
        ),
        TopicSpec(
            TopicKind.FRAMES,
            FrameHeader,
            0,
            False,
            True,
            "Analysis frames: b'INF1', uint32 header length, FrameHeader JSON, JPEG bytes. Dropped, never queued.",
        ),
        TopicSpec(
            TopicKind.DETECTIONS,
            Detections,
            1,
            False,
            False,
            "All detections of one frame by one detector, with the frame reference and pose passed through.",
        ),
        TopicSpec(
            TopicKind.TRACKED,
            Detections,
            1,
            False,
            False,
            "Detections of one frame with their multi-object track ids (stable while the object is in view).",
        ),
        TopicSpec(
            TopicKind.TRACKS,
            TrackUpdate,
            1,
            False,
            False,
            "Single-object track updates (box, state, confidence) after each frame.",
        ),
        TopicSpec(
            TopicKind.LOCALIZED,
            LocalizedObject,
            1,
            False,
            False,
            "One object's WGS84/UTM fix at one frame, with CE90/LE90, speed and heading.",
        ),
        TopicSpec(
            TopicKind.COMMAND_ACK,
            CommandAck,
            1,
            False,
            False,
            "Acknowledgement of an operator command by the service that handled it.",
        ),
        TopicSpec(
            TopicKind.LIDAR_SCANS,
            LidarScanHeader,
            0,
            False,
            True,
            "LiDAR scans: b'INL1', uint32 header length, LidarScanHeader JSON, float32 points.",
        ),
        TopicSpec(
            TopicKind.OBSTACLES,
            ObstacleReport,
            1,
            False,
            False,
            "Obstacles fused from a USV pair's two LiDAR views, each reported once.",
        ),
        TopicSpec(
            TopicKind.OBJECT_EVENTS,
            ObjectEvent,
            1,
            False,
            False,
            "One event per tracked object: new, then updates (rate-limited), then end after a time unseen.",
        ),
        TopicSpec(
            TopicKind.ALERTS,
            Alert,
            1,
            False,
            False,
            "Alerts (zone entry, loitering, speeding, asset offline), each raised once per cause.",
        ),
        TopicSpec(
            TopicKind.DEAD_LETTER,
            DeadLetter,
            1,
            False,
            False,
            "Messages a service refused, with the reason and the first bytes of the payload.",
        ),
        TopicSpec(
            TopicKind.RECORDINGS,
            RecordingSegment,
            1,
            False,
            False,
            "A camera's recorded MPEG-TS segment (H.264 and KLV as received), closed or removed by retention.",
        ),
    )
}

COMMAND_MODELS: dict[CommandKind, type[Message]] = {
    CommandKind.ZOOM: ZoomCommand,
    CommandKind.POINT: PointCommand,
    CommandKind.TRACK_START: TrackStartCommand,
    CommandKind.TRACK_STOP: TrackStopCommand,
}
COMMAND_QOS = 1
COMMAND_PATTERN = topics.pattern(TopicKind.COMMAND)


def model_for(kind: TopicKind, command: CommandKind | None = None) -> type[Message]:
    """The payload model of a topic kind (for commands, of the command kind)."""
    if kind is TopicKind.COMMAND:
        if command is None:
            raise ValueError("a command topic needs its command kind")
        return COMMAND_MODELS[command]
    return TOPICS[kind].model
