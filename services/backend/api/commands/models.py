"""Request and response models of the commands domain."""

from __future__ import annotations

from enum import StrEnum
from typing import Any, Self

from pydantic import AwareDatetime, Field, model_validator

from services.backend.api.common import ListQuery, Name, StrictModel
from shared.contracts.commands import GeoTarget, PixelTarget
from shared.contracts.common import BBox, ObjectClass
from shared.contracts.topics import CommandKind
from shared.contracts.tracks import TrackerKind


class CommandStatus(StrEnum):
    """Where a command stands: pending until acknowledged, or timed out."""

    PENDING = "pending"
    ACCEPTED = "accepted"
    DONE = "done"
    REJECTED = "rejected"
    FAILED = "failed"
    TIMEOUT = "timeout"


class Target(StrictModel):
    """The camera a command is for."""

    asset: Name = Field(title="Target asset")
    camera: Name = Field(title="Target camera")


class ZoomRequest(Target):
    """Set a camera's zoom."""

    zoom: float = Field(ge=1.0, le=200.0, title="Zoom factor (1 = widest)")


class PointRequest(Target):
    """Point a camera at a map location or at a pixel of the video (exactly one)."""

    location: GeoTarget | None = Field(default=None, title="Location on the map")
    pixel: PixelTarget | None = Field(default=None, title="Pixel in the video")

    @model_validator(mode="after")
    def _one_target(self) -> Self:
        if (self.location is None) == (self.pixel is None):
            raise ValueError("give exactly one of location or pixel")
        return self


class TrackStartRequest(Target):
    """Start following the object in a box drawn on the video."""

    box: BBox = Field(title="Box in the image (px)")
    frame_seq: int | None = Field(default=None, ge=0, title="Frame the box was drawn on (latest if null)")
    tracker: TrackerKind = Field(default=TrackerKind.CSRT, title="Tracker")
    label: ObjectClass = Field(default=ObjectClass.UNKNOWN, title="Object class")


class TrackStopRequest(Target):
    """Stop a track."""

    track_id: str = Field(min_length=1, max_length=64, title="Track to stop")


class CommandLogEntry(StrictModel):
    """One step of a command's life: issued, acknowledged, timed out, or not sent."""

    event: str = Field(title="issued, ack, timeout or unsent")
    status: str = Field(title="Status this step reported")
    time: AwareDatetime = Field(title="When")
    handled_by: str | None = Field(default=None, title="Service that acknowledged it")
    reason: str | None = Field(default=None, title="Why it was rejected or failed")
    track_id: str | None = Field(default=None, title="Track created by a start command")


class CommandRecord(StrictModel):
    """A command as sent, with who sent it and when (audit), and its outcome."""

    id: str = Field(title="Command (message) id")
    kind: CommandKind = Field(title="Command kind")
    asset: str = Field(title="Target asset")
    camera: str = Field(title="Target camera")
    issued_by: str = Field(title="User who issued it")
    issued_at: AwareDatetime = Field(title="When it was issued")
    status: CommandStatus = Field(title="Outcome so far")
    deadline_at: AwareDatetime = Field(title="When it times out without acknowledgement")
    updated_at: AwareDatetime = Field(title="Last change")
    handled_by: str | None = Field(default=None, title="Service that acknowledged it")
    reason: str | None = Field(default=None, title="Why it was rejected or failed")
    track_id: str | None = Field(default=None, title="Track created by a start command")
    payload: dict[str, Any] = Field(title="The MQTT command message as sent")
    log: list[CommandLogEntry] = Field(default_factory=list, title="Its steps, oldest first (detail only)")


class CommandQuery(ListQuery):
    """Filters of the command list (the audit trail)."""

    asset: list[Name] | None = Field(default=None, title="Target assets")
    camera: list[Name] | None = Field(default=None, title="Target cameras")
    kind: list[CommandKind] | None = Field(default=None, title="Command kinds")
    status: list[CommandStatus] | None = Field(default=None, title="Statuses")
    issued_by: list[str] | None = Field(default=None, title="Users who issued them")


class CommandPage(StrictModel):
    """A page of commands."""

    items: list[CommandRecord] = Field(title="Commands")
    next_cursor: str | None = Field(title="Cursor of the next page; null on the last page")
