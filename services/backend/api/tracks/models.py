"""Request and response models of the tracks domain."""

from __future__ import annotations

from typing import Literal

from pydantic import AwareDatetime, Field

from services.backend.api.common import ListQuery, Name, StrictModel
from shared.contracts.common import BBox, GeoPosition, ObjectClass
from shared.contracts.localization import Uncertainty
from shared.contracts.tracks import TrackerKind, TrackState


class TrajectoryPoint(StrictModel):
    """One downsampled point of a track's trajectory."""

    time: AwareDatetime = Field(title="Capture time of the fix")
    lat: float = Field(title="Latitude (deg)")
    lon: float = Field(title="Longitude (deg)")
    alt_m: float = Field(title="Altitude (m)")
    speed_mps: float | None = Field(default=None, title="Speed over ground (m/s)")
    heading_deg: float | None = Field(default=None, title="Heading from true north (deg)")


class TrackItem(StrictModel):
    """A track's latest state (from the tracker) and position (from localization)."""

    track_id: str = Field(title="Track id")
    asset: str = Field(title="Asset")
    camera: str = Field(title="Camera")
    tracker: TrackerKind | None = Field(default=None, title="Tracker")
    label: ObjectClass | None = Field(default=None, title="Object class")
    state: TrackState | None = Field(default=None, title="Track state")
    box: BBox | None = Field(default=None, title="Latest box (px)")
    confidence: float | None = Field(default=None, title="Tracker confidence")
    command_id: str | None = Field(default=None, title="Start command that created it")
    frame_seq: int | None = Field(default=None, title="Frame of the latest update")
    first_seen: AwareDatetime | None = Field(default=None, title="First seen")
    last_seen: AwareDatetime | None = Field(default=None, title="Last seen")
    position: GeoPosition | None = Field(default=None, title="Latest position")
    uncertainty: Uncertainty | None = Field(default=None, title="Error estimate of the latest position")
    speed_mps: float | None = Field(default=None, title="Speed over ground (m/s)")
    heading_deg: float | None = Field(default=None, title="Heading from true north (deg)")
    score: float | None = Field(default=None, title="Score of the latest fix")


class TrackDetail(TrackItem):
    """A track with its trajectory (oldest point first)."""

    trajectory: list[TrajectoryPoint] = Field(default_factory=list, title="Downsampled trajectory")


class TrackQuery(ListQuery):
    """Filters of the track list (time range on last seen)."""

    asset: list[Name] | None = Field(default=None, title="Assets")
    camera: list[Name] | None = Field(default=None, title="Cameras")
    label: list[ObjectClass] | None = Field(default=None, title="Object classes")
    state: list[TrackState] | None = Field(default=None, title="Track states")
    format: Literal["json", "geojson"] | None = Field(default=None, title="Output format")


class TrackFormatQuery(StrictModel):
    """Output format of one track."""

    format: Literal["json", "geojson"] | None = Field(default=None, title="Output format")


class TrackPage(StrictModel):
    """A page of tracks, most recently seen first unless sorted otherwise."""

    items: list[TrackItem] = Field(title="Tracks")
    next_cursor: str | None = Field(title="Cursor of the next page; null on the last page")
