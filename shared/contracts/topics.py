"""The platform's one versioned MQTT topic tree: builders, filters and parsers.

No other module writes a topic string by hand. Every topic lives under ``inus/v1``; names of
assets, cameras, services and instances are single topic levels made of ``[A-Za-z0-9_-]``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import StrEnum
from functools import lru_cache

ROOT = "inus"
VERSION = "v1"
PREFIX = f"{ROOT}/{VERSION}"
SHARED_PREFIX = "$share"

_NAME = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


class TopicError(ValueError):
    """A topic or a topic level that the tree does not allow."""


class CommandKind(StrEnum):
    """Operator commands; each has its own topic level under a camera."""

    ZOOM = "zoom"
    POINT = "point"
    TRACK_START = "track_start"
    TRACK_STOP = "track_stop"


class TopicKind(StrEnum):
    """Every kind of topic in the tree."""

    SERVICE_AVAILABILITY = "service_availability"
    ASSET_STATUS = "asset_status"
    TELEMETRY = "telemetry"
    FRAMES = "frames"
    DETECTIONS = "detections"
    TRACKED = "tracked"
    TRACKS = "tracks"
    LOCALIZED = "localized"
    COMMAND = "command"
    COMMAND_ACK = "command_ack"
    LIDAR_SCANS = "lidar_scans"
    OBSTACLES = "obstacles"
    OBJECT_EVENTS = "object_events"
    ALERTS = "alerts"
    DEAD_LETTER = "dead_letter"


def check_name(value: str, what: str = "name") -> str:
    """Return ``value`` if it is a valid single topic level, else raise :class:`TopicError`."""
    if not isinstance(value, str) or not _NAME.match(value):
        raise TopicError(f"invalid {what} {value!r}: use 1-64 characters of [A-Za-z0-9_-]")
    return value


@lru_cache(maxsize=8192)
def validate_publish_topic(topic: str) -> str:
    """Refuse wildcards, empty levels and topics outside the tree, as a broker would on publish."""
    if not topic or "+" in topic or "#" in topic or "\x00" in topic:
        raise TopicError(f"invalid publish topic {topic!r}: wildcards and NUL are not allowed")
    if not topic.startswith(PREFIX + "/") or "" in topic.split("/"):
        raise TopicError(f"invalid publish topic {topic!r}: must be a non-empty path under {PREFIX}/")
    return topic


def validate_filter(topic_filter: str) -> str:
    """Check an MQTT subscription filter: ``+`` fills a whole level, ``#`` only as the last level."""
    levels = topic_filter.split("/")
    if not topic_filter or "\x00" in topic_filter:
        raise TopicError(f"invalid filter {topic_filter!r}")
    for i, level in enumerate(levels):
        if "+" in level and level != "+":
            raise TopicError(f"invalid filter {topic_filter!r}: '+' must fill a whole level")
        if "#" in level and (level != "#" or i != len(levels) - 1):
            raise TopicError(f"invalid filter {topic_filter!r}: '#' only as the whole last level")
    return topic_filter


def shared(group: str, topic_filter: str) -> str:
    """Wrap a filter in an MQTT v5 shared subscription ``$share/{group}/{filter}``."""
    return f"{SHARED_PREFIX}/{check_name(group, 'share group')}/{validate_filter(topic_filter)}"


def _camera_base(asset: str, camera: str) -> str:
    return f"{PREFIX}/assets/{check_name(asset, 'asset')}/cameras/{check_name(camera, 'camera')}"


# --- builders -------------------------------------------------------------------------------------


def service_availability(service: str, instance: str) -> str:
    """Retained online/offline state (and last will) of one service instance."""
    return f"{PREFIX}/services/{check_name(service, 'service')}/{check_name(instance, 'instance')}/availability"


def asset_status(asset: str) -> str:
    """Retained status (and last will) of one asset."""
    return f"{PREFIX}/assets/{check_name(asset, 'asset')}/status"


def telemetry(asset: str) -> str:
    """Normalized telemetry samples of one asset."""
    return f"{PREFIX}/assets/{check_name(asset, 'asset')}/telemetry"


def frames(asset: str, camera: str) -> str:
    """Binary analysis frames (header + JPEG) of one camera, QoS 0."""
    return f"{_camera_base(asset, camera)}/frames"


def detections(asset: str, camera: str) -> str:
    """Per-frame detections of one camera."""
    return f"{_camera_base(asset, camera)}/detections"


def tracked(asset: str, camera: str) -> str:
    """Per-frame detections of one camera with their multi-object track ids assigned."""
    return f"{_camera_base(asset, camera)}/tracked"


def tracks(asset: str, camera: str) -> str:
    """Single-object track updates of one camera."""
    return f"{_camera_base(asset, camera)}/tracks"


def localized(asset: str, camera: str) -> str:
    """Localized (WGS84/UTM) fixes of detected or tracked objects seen by one camera."""
    return f"{_camera_base(asset, camera)}/localized"


def command(asset: str, camera: str, kind: CommandKind | str) -> str:
    """An operator command addressed to one camera."""
    return f"{_camera_base(asset, camera)}/commands/{CommandKind(kind).value}"


def command_ack(asset: str, camera: str) -> str:
    """Acknowledgements of commands addressed to one camera."""
    return f"{_camera_base(asset, camera)}/acks"


def lidar_scans(asset: str, sensor: str) -> str:
    """Binary LiDAR scans (header + float32 points) of one USV sensor, QoS 0."""
    return f"{PREFIX}/assets/{check_name(asset, 'asset')}/lidars/{check_name(sensor, 'sensor')}/scans"


def obstacles(group: str) -> str:
    """Fused obstacles reported by the USV fusion of one USV pair (group)."""
    return f"{PREFIX}/fusion/{check_name(group, 'group')}/obstacles"


def object_events(asset: str, camera: str) -> str:
    """Lifecycle (new, update, end) of the object events of one camera's tracked objects."""
    return f"{PREFIX}/events/{check_name(asset, 'asset')}/{check_name(camera, 'camera')}"


def alerts(service: str) -> str:
    """Alerts raised by one service (zone entries, loitering, speeding, assets offline)."""
    return f"{PREFIX}/alerts/{check_name(service, 'service')}"


def dead_letter(service: str) -> str:
    """Messages a service refused, with the reason."""
    return f"{PREFIX}/deadletter/{check_name(service, 'service')}"


# --- filters --------------------------------------------------------------------------------------


class Filters:
    """Subscription filters over the tree (wildcards at whole levels only)."""

    ALL = f"{PREFIX}/#"
    SERVICE_AVAILABILITY = f"{PREFIX}/services/+/+/availability"
    ASSET_STATUS = f"{PREFIX}/assets/+/status"
    TELEMETRY = f"{PREFIX}/assets/+/telemetry"
    FRAMES = f"{PREFIX}/assets/+/cameras/+/frames"
    DETECTIONS = f"{PREFIX}/assets/+/cameras/+/detections"
    TRACKED = f"{PREFIX}/assets/+/cameras/+/tracked"
    TRACKS = f"{PREFIX}/assets/+/cameras/+/tracks"
    LOCALIZED = f"{PREFIX}/assets/+/cameras/+/localized"
    COMMANDS = f"{PREFIX}/assets/+/cameras/+/commands/+"
    COMMAND_ACKS = f"{PREFIX}/assets/+/cameras/+/acks"
    LIDAR_SCANS = f"{PREFIX}/assets/+/lidars/+/scans"
    OBSTACLES = f"{PREFIX}/fusion/+/obstacles"
    OBJECT_EVENTS = f"{PREFIX}/events/+/+"
    ALERTS = f"{PREFIX}/alerts/+"
    DEAD_LETTER = f"{PREFIX}/deadletter/+"

    @staticmethod
    def commands(kind: CommandKind | str) -> str:
        """All cameras' commands of one kind."""
        return f"{PREFIX}/assets/+/cameras/+/commands/{CommandKind(kind).value}"

    @staticmethod
    def camera(asset: str, camera: str, leaf: str) -> str:
        """One camera's topics of one leaf (``frames``, ``detections``...)."""
        return f"{_camera_base(asset, camera)}/{check_name(leaf, 'leaf')}"


# --- parser ---------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ParsedTopic:
    """What a topic names: its kind and the levels that identify the sender or target."""

    kind: TopicKind
    asset: str | None = None
    camera: str | None = None
    sensor: str | None = None
    service: str | None = None
    instance: str | None = None
    group: str | None = None
    command: CommandKind | None = None


@lru_cache(maxsize=8192)
def parse(topic: str) -> ParsedTopic:
    """Parse a concrete topic of the tree, raising :class:`TopicError` for anything else (cached)."""
    parts = topic.split("/")
    if len(parts) < 3 or parts[0] != ROOT or parts[1] != VERSION:
        raise TopicError(f"topic {topic!r} is not under {PREFIX}/")
    rest = parts[2:]
    for level in rest:
        check_name(level, "topic level")
    match rest:
        case ["services", service, instance, "availability"]:
            return ParsedTopic(TopicKind.SERVICE_AVAILABILITY, service=service, instance=instance)
        case ["assets", asset, "status"]:
            return ParsedTopic(TopicKind.ASSET_STATUS, asset=asset)
        case ["assets", asset, "telemetry"]:
            return ParsedTopic(TopicKind.TELEMETRY, asset=asset)
        case ["assets", asset, "lidars", sensor, "scans"]:
            return ParsedTopic(TopicKind.LIDAR_SCANS, asset=asset, sensor=sensor)
        case ["assets", asset, "cameras", camera, "commands", kind] if kind in CommandKind._value2member_map_:
            return ParsedTopic(TopicKind.COMMAND, asset=asset, camera=camera, command=CommandKind(kind))
        case ["assets", asset, "cameras", camera, "acks"]:
            return ParsedTopic(TopicKind.COMMAND_ACK, asset=asset, camera=camera)
        case ["assets", asset, "cameras", camera, leaf] if leaf in _CAMERA_LEAVES:
            return ParsedTopic(_CAMERA_LEAVES[leaf], asset=asset, camera=camera)
        case ["fusion", group, "obstacles"]:
            return ParsedTopic(TopicKind.OBSTACLES, group=group)
        case ["events", asset, camera]:
            return ParsedTopic(TopicKind.OBJECT_EVENTS, asset=asset, camera=camera)
        case ["alerts", service]:
            return ParsedTopic(TopicKind.ALERTS, service=service)
        case ["deadletter", service]:
            return ParsedTopic(TopicKind.DEAD_LETTER, service=service)
    raise TopicError(f"topic {topic!r} is not part of the {PREFIX} tree")


_CAMERA_LEAVES = {
    "frames": TopicKind.FRAMES,
    "detections": TopicKind.DETECTIONS,
    "tracked": TopicKind.TRACKED,
    "tracks": TopicKind.TRACKS,
    "localized": TopicKind.LOCALIZED,
}
