"""The platform's one versioned MQTT topic tree (``TREE``) and what is derived from it: builders, filters, parser.

No other module writes a topic string by hand. Every topic lives under ``inus/v1``; names of
assets, cameras, services and instances are single topic levels made of ``[A-Za-z0-9_-]``.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from functools import lru_cache
from typing import ParamSpec, cast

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
    SERVICE_STATUS = "service_status"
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
    RECORDINGS = "recordings"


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


TREE: dict[TopicKind, str] = {
    TopicKind.SERVICE_AVAILABILITY: "services/{service}/{instance}/availability",
    TopicKind.SERVICE_STATUS: "services/{service}/{instance}/status",
    TopicKind.ASSET_STATUS: "assets/{asset}/status",
    TopicKind.TELEMETRY: "assets/{asset}/telemetry",
    TopicKind.FRAMES: "assets/{asset}/cameras/{camera}/frames",
    TopicKind.DETECTIONS: "assets/{asset}/cameras/{camera}/detections",
    TopicKind.TRACKED: "assets/{asset}/cameras/{camera}/tracked",
    TopicKind.TRACKS: "assets/{asset}/cameras/{camera}/tracks",
    TopicKind.LOCALIZED: "assets/{asset}/cameras/{camera}/localized",
    TopicKind.COMMAND: "assets/{asset}/cameras/{camera}/commands/{command}",
    TopicKind.COMMAND_ACK: "assets/{asset}/cameras/{camera}/acks",
    TopicKind.LIDAR_SCANS: "assets/{asset}/lidars/{sensor}/scans",
    TopicKind.OBSTACLES: "fusion/{group}/obstacles",
    TopicKind.OBJECT_EVENTS: "events/{asset}/{camera}",
    TopicKind.ALERTS: "alerts/{service}",
    TopicKind.DEAD_LETTER: "deadletter/{service}",
    TopicKind.RECORDINGS: "assets/{asset}/cameras/{camera}/recordings",
}
"""The tree under ``inus/v1``, declared once: each kind's levels, literal or ``{named}``. The builders, the
filters, the parser and the registry's patterns (hence ACLs, schemas and docs) are all derived from it.
A ``{command}`` level holds a :class:`CommandKind`; every other named level a name (:func:`check_name`)."""

WILD = "+"


@dataclass(frozen=True, slots=True)
class _Level:
    literal: str | None
    name: str | None


def _levels(kind: TopicKind) -> tuple[_Level, ...]:
    out = []
    for part in TREE[kind].split("/"):
        named = part.startswith("{") and part.endswith("}")
        out.append(_Level(None, part[1:-1]) if named else _Level(part, None))
    return tuple(out)


_LEVELS: dict[TopicKind, tuple[_Level, ...]] = {kind: _levels(kind) for kind in TopicKind}
_NAMES: dict[TopicKind, frozenset[str]] = {
    kind: frozenset(level.name for level in levels if level.name) for kind, levels in _LEVELS.items()
}
_FORMATS: dict[TopicKind, str] = {kind: f"{PREFIX}/{TREE[kind]}" for kind in TopicKind}


def _value(name: str, value: str | CommandKind) -> str:
    if name == "command":
        return CommandKind(value).value
    return check_name(str(value), name)


def pattern(kind: TopicKind) -> str:
    """The kind's full topic with ``{named}`` placeholders (``inus/v1/assets/{asset}/telemetry``)."""
    return _FORMATS[kind]


def topic(kind: TopicKind, **levels: str | CommandKind) -> str:
    """The concrete topic of ``kind``, every named level given and checked: ``topic(TELEMETRY, asset="uav1")``."""
    names = _NAMES[kind]
    if len(levels) != len(names) or not names.issuperset(levels):
        raise TopicError(f"topic {kind.value} takes the levels {sorted(names)}, not {sorted(levels)}")
    for name, value in levels.items():
        levels[name] = CommandKind(value).value if name == "command" else check_name(value, name)
    return _FORMATS[kind].format_map(levels)


def topic_filter(kind: TopicKind, **levels: str | CommandKind) -> str:
    """The subscription filter of ``kind``: the named levels given, ``+`` for the others."""
    parts = []
    for level in _LEVELS[kind]:
        if level.name is None:
            parts.append(str(level.literal))
        else:
            value = levels.pop(level.name, WILD)
            parts.append(WILD if value == WILD else _value(level.name, value))
    if levels:
        raise TopicError(f"topic {kind.value} has no level {sorted(levels)}")
    return f"{PREFIX}/" + "/".join(parts)


P = ParamSpec("P")


def _cached(builder: Callable[P, str]) -> Callable[P, str]:
    """``lru_cache`` that keeps the builder's signature for the type checker."""
    return cast("Callable[P, str]", lru_cache(maxsize=4096)(builder))


# --- builders (cached: a service builds the same few topics over and over) ----------------------------


@_cached
def service_availability(service: str, instance: str) -> str:
    """Retained online/offline state (and last will) of one service instance."""
    return topic(TopicKind.SERVICE_AVAILABILITY, service=service, instance=instance)


@_cached
def service_status(service: str, instance: str) -> str:
    """Periodic counters (processed, dropped as stale, lag) of one service instance."""
    return topic(TopicKind.SERVICE_STATUS, service=service, instance=instance)


@_cached
def asset_status(asset: str) -> str:
    """Retained status (and last will) of one asset."""
    return topic(TopicKind.ASSET_STATUS, asset=asset)


@_cached
def telemetry(asset: str) -> str:
    """Normalized telemetry samples of one asset."""
    return topic(TopicKind.TELEMETRY, asset=asset)


@_cached
def frames(asset: str, camera: str) -> str:
    """Binary analysis frames (header + JPEG) of one camera, QoS 0."""
    return topic(TopicKind.FRAMES, asset=asset, camera=camera)


@_cached
def detections(asset: str, camera: str) -> str:
    """Per-frame detections of one camera."""
    return topic(TopicKind.DETECTIONS, asset=asset, camera=camera)


@_cached
def tracked(asset: str, camera: str) -> str:
    """Per-frame detections of one camera with their multi-object track ids assigned."""
    return topic(TopicKind.TRACKED, asset=asset, camera=camera)


@_cached
def tracks(asset: str, camera: str) -> str:
    """Single-object track updates of one camera."""
    return topic(TopicKind.TRACKS, asset=asset, camera=camera)


@_cached
def localized(asset: str, camera: str) -> str:
    """Localized (WGS84/UTM) fixes of detected or tracked objects seen by one camera."""
    return topic(TopicKind.LOCALIZED, asset=asset, camera=camera)


@_cached
def command(asset: str, camera: str, kind: CommandKind | str) -> str:
    """An operator command addressed to one camera."""
    return topic(TopicKind.COMMAND, asset=asset, camera=camera, command=kind)


@_cached
def command_ack(asset: str, camera: str) -> str:
    """Acknowledgements of commands addressed to one camera."""
    return topic(TopicKind.COMMAND_ACK, asset=asset, camera=camera)


@_cached
def lidar_scans(asset: str, sensor: str) -> str:
    """Binary LiDAR scans (header + float32 points) of one USV sensor, QoS 0."""
    return topic(TopicKind.LIDAR_SCANS, asset=asset, sensor=sensor)


@_cached
def obstacles(group: str) -> str:
    """Fused obstacles reported by the USV fusion of one USV pair (group)."""
    return topic(TopicKind.OBSTACLES, group=group)


@_cached
def object_events(asset: str, camera: str) -> str:
    """Lifecycle (new, update, end) of the object events of one camera's tracked objects."""
    return topic(TopicKind.OBJECT_EVENTS, asset=asset, camera=camera)


@_cached
def alerts(service: str) -> str:
    """Alerts raised by one service (zone entries, loitering, speeding, assets offline)."""
    return topic(TopicKind.ALERTS, service=service)


@_cached
def recordings(asset: str, camera: str) -> str:
    """Segments of one camera's recording, closed or removed."""
    return topic(TopicKind.RECORDINGS, asset=asset, camera=camera)


@_cached
def dead_letter(service: str) -> str:
    """Messages a service refused, with the reason."""
    return topic(TopicKind.DEAD_LETTER, service=service)


# --- filters --------------------------------------------------------------------------------------


_CAMERA_LEAF: dict[str, TopicKind] = {
    str(levels[-1].literal): kind
    for kind, levels in _LEVELS.items()
    if [level.literal for level in levels[:-1]] == ["assets", None, "cameras", None] and levels[-1].literal
}
"""The kinds that are one literal level below a camera (``frames``, ``detections``, ... ``acks``)."""


class Filters:
    """Subscription filters over the tree (wildcards at whole levels only), each derived from ``TREE``."""

    ALL = f"{PREFIX}/#"
    SERVICE_AVAILABILITY = topic_filter(TopicKind.SERVICE_AVAILABILITY)
    SERVICE_STATUS = topic_filter(TopicKind.SERVICE_STATUS)
    ASSET_STATUS = topic_filter(TopicKind.ASSET_STATUS)
    TELEMETRY = topic_filter(TopicKind.TELEMETRY)
    FRAMES = topic_filter(TopicKind.FRAMES)
    DETECTIONS = topic_filter(TopicKind.DETECTIONS)
    TRACKED = topic_filter(TopicKind.TRACKED)
    TRACKS = topic_filter(TopicKind.TRACKS)
    LOCALIZED = topic_filter(TopicKind.LOCALIZED)
    COMMANDS = topic_filter(TopicKind.COMMAND)
    COMMAND_ACKS = topic_filter(TopicKind.COMMAND_ACK)
    LIDAR_SCANS = topic_filter(TopicKind.LIDAR_SCANS)
    OBSTACLES = topic_filter(TopicKind.OBSTACLES)
    OBJECT_EVENTS = topic_filter(TopicKind.OBJECT_EVENTS)
    ALERTS = topic_filter(TopicKind.ALERTS)
    DEAD_LETTER = topic_filter(TopicKind.DEAD_LETTER)
    RECORDINGS = topic_filter(TopicKind.RECORDINGS)

    @staticmethod
    def commands(kind: CommandKind | str) -> str:
        """All cameras' commands of one kind."""
        return topic_filter(TopicKind.COMMAND, command=kind)

    @staticmethod
    def camera(asset: str, camera: str, leaf: str) -> str:
        """One camera's topics of one leaf (``frames``, ``detections``, ``tracks``, ``localized``, ...)."""
        if leaf not in _CAMERA_LEAF:
            raise TopicError(f"no camera topic {leaf!r}: one of {sorted(_CAMERA_LEAF)}")
        return topic_filter(_CAMERA_LEAF[leaf], asset=asset, camera=camera)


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


def _match(levels: tuple[_Level, ...], rest: list[str]) -> dict[str, str] | None:
    if len(levels) != len(rest):
        return None
    named: dict[str, str] = {}
    for level, value in zip(levels, rest, strict=True):
        if level.name is None:
            if value != level.literal:
                return None
        elif level.name == "command" and value not in CommandKind._value2member_map_:
            return None
        else:
            named[level.name] = value
    return named


@lru_cache(maxsize=8192)
def parse(topic: str) -> ParsedTopic:
    """Parse a concrete topic of the tree, raising :class:`TopicError` for anything else (cached)."""
    parts = topic.split("/")
    if len(parts) < 3 or parts[0] != ROOT or parts[1] != VERSION:
        raise TopicError(f"topic {topic!r} is not under {PREFIX}/")
    rest = parts[2:]
    for level in rest:
        check_name(level, "topic level")
    for kind, levels in _LEVELS.items():
        named = _match(levels, rest)
        if named is None:
            continue
        command = named.pop("command", None)
        return ParsedTopic(kind, command=CommandKind(command) if command else None, **named)
    raise TopicError(f"topic {topic!r} is not part of the {PREFIX} tree")


def kind_of(topic: str) -> TopicKind | None:
    """The kind of a concrete topic of the tree, or None for one outside it."""
    try:
        return parse(topic).kind
    except TopicError:
        return None
