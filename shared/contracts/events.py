"""Object-level events (one per tracked object, new -> update -> end) and the alerts they raise."""

from __future__ import annotations

from enum import StrEnum

from pydantic import AwareDatetime, Field

from shared.contracts.base import Message, Model, Name
from shared.contracts.common import GeoPosition, ObjectClass


class EventPhase(StrEnum):
    """Where an event is in its lifecycle."""

    NEW = "new"
    UPDATE = "update"
    END = "end"


class ClassVote(Model):
    """How many fixes voted for one class."""

    label: ObjectClass = Field(title="Object class")
    votes: int = Field(ge=1, title="Fixes that gave this class")


class Sighting(Model):
    """A camera of an asset that saw the object."""

    asset: str = Field(min_length=1, max_length=64, title="Asset")
    camera: str = Field(min_length=1, max_length=64, title="Camera")


class TrajectoryPoint(Model):
    """One kept point of the object's path (downsampled in time)."""

    time: AwareDatetime = Field(title="Capture time (UTC)")
    lat: float = Field(ge=-90, le=90, title="Latitude (deg, WGS84)")
    lon: float = Field(ge=-180, le=180, title="Longitude (deg, WGS84)")
    ce90_m: float = Field(ge=0, title="Horizontal circular error, 90% (m)")


class ObjectEvent(Message):
    """One tracked object's event as it stands after its newest fix; ``event_id`` is stable over the lifecycle."""

    event_id: str = Field(min_length=1, max_length=128, title="Stable id of the event")
    phase: EventPhase = Field(title="new, update or end")
    object_id: str = Field(min_length=1, max_length=128, title="Track id of the object")
    asset: str = Field(min_length=1, max_length=64, title="Asset whose camera tracks it")
    camera: str = Field(min_length=1, max_length=64, title="Camera that tracks it")
    label: ObjectClass = Field(title="Class with the most votes")
    votes: list[ClassVote] = Field(min_length=1, max_length=8, title="Votes per class")
    first_seen: AwareDatetime = Field(title="Capture time of the first fix")
    last_seen: AwareDatetime = Field(title="Capture time of the newest fix")
    fixes: int = Field(ge=1, title="Localized fixes absorbed")
    best_score: float = Field(ge=0, le=1, title="Best detection or tracker score")
    best_frame_seq: int = Field(ge=0, title="Frame of the best score")
    sightings: list[Sighting] = Field(min_length=1, max_length=64, title="Cameras and assets that saw it")
    position: GeoPosition = Field(title="Newest position")
    ce90_m: float = Field(ge=0, title="CE90 of the newest position (m)")
    le90_m: float = Field(ge=0, title="LE90 of the newest position (m)")
    speed_mps: float | None = Field(default=None, ge=0, le=200, title="Current speed over ground (m/s)")
    heading_deg: float | None = Field(default=None, ge=0, lt=360, title="Current heading from true north (deg)")
    trajectory: list[TrajectoryPoint] = Field(max_length=2000, title="Downsampled path, oldest first")
    zones: list[Name] = Field(default_factory=list, max_length=256, title="Zones it is inside now")


class AlertKind(StrEnum):
    """What raised an alert (``stream_stalled``: a camera stream of an asset went stalled or failed;
    ``recording_stopped``: a camera's recording stopped, its disk low or a write failing)."""

    ZONE_ENTRY = "zone_entry"
    LOITERING = "loitering"
    SPEEDING = "speeding"
    ASSET_OFFLINE = "asset_offline"
    STREAM_STALLED = "stream_stalled"
    RECORDING_STOPPED = "recording_stopped"


class Severity(StrEnum):
    """How urgent an alert is."""

    INFO = "info"
    WARNING = "warning"
    CRITICAL = "critical"


class Alert(Message):
    """Something the officer must look at; ``id`` is deterministic, so one cause raises one alert."""

    kind: AlertKind = Field(title="What raised it")
    severity: Severity = Field(title="Severity")
    message: str = Field(min_length=1, max_length=500, title="Human-readable text")
    raised_at: AwareDatetime = Field(title="Capture time of the fix (or status) that raised it")
    event_id: str | None = Field(default=None, max_length=128, title="Object event that raised it")
    zone_id: str | None = Field(default=None, max_length=128, title="Zone it concerns")
    asset: str | None = Field(default=None, max_length=64, title="Asset it concerns")
    label: ObjectClass | None = Field(default=None, title="Class of the object")
    position: GeoPosition | None = Field(default=None, title="Where it happened")
    repeats: int = Field(
        default=0, ge=0, title="Alerts of the same rule held back by its rate limit and grouped into this one"
    )
    acknowledged_by: str | None = Field(default=None, max_length=64, title="Officer who acknowledged it")
    acknowledged_at: AwareDatetime | None = Field(default=None, title="When it was acknowledged (UTC)")
