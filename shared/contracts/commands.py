"""Operator commands to cameras and trackers, and their acknowledgements."""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Literal, Self

from pydantic import Field, TypeAdapter, model_validator

from shared.contracts.base import Message, Model
from shared.contracts.common import BBox, ObjectClass
from shared.contracts.topics import CommandKind
from shared.contracts.tracks import TrackerKind


class _CommandBase(Message):
    """What every command carries: who sent it and which camera it is for."""

    asset: str = Field(min_length=1, max_length=64, title="Target asset")
    camera: str = Field(min_length=1, max_length=64, title="Target camera")
    issued_by: str = Field(min_length=1, max_length=64, title="User or system that issued it")


class ZoomCommand(_CommandBase):
    """Set a camera's zoom (optical where the source supports it, digital otherwise)."""

    kind: Literal["zoom"] = "zoom"
    zoom: float = Field(ge=1.0, le=200.0, title="Zoom factor (1 = widest)")


class GeoTarget(Model):
    """A WGS84 location to look at."""

    lat: float = Field(ge=-90, le=90, title="Latitude (deg)")
    lon: float = Field(ge=-180, le=180, title="Longitude (deg)")
    alt_m: float | None = Field(default=None, ge=-1000, le=10000, title="Height above ellipsoid (m); ground if None")


class PixelTarget(Model):
    """A pixel of a given frame to look at (clicked in the video)."""

    u: float = Field(ge=0, title="Column (px)")
    v: float = Field(ge=0, title="Row (px)")
    frame_seq: int | None = Field(default=None, ge=0, title="Frame the pixel was clicked in")


class PointCommand(_CommandBase):
    """Point a camera at a location on the map or in the video."""

    kind: Literal["point"] = "point"
    location: GeoTarget | None = Field(default=None, title="Location on the map")
    pixel: PixelTarget | None = Field(default=None, title="Pixel in the video")

    @model_validator(mode="after")
    def _one_target(self) -> Self:
        if (self.location is None) == (self.pixel is None):
            raise ValueError("give exactly one of location or pixel")
        return self


class TrackStartCommand(_CommandBase):
    """Start following the object in a box drawn on the video."""

    kind: Literal["track_start"] = "track_start"
    box: BBox = Field(title="Box in the image of frame_seq (px)")
    frame_seq: int | None = Field(default=None, ge=0, title="Frame the box was drawn on (latest if None)")
    tracker: TrackerKind = Field(default=TrackerKind.CSRT, title="Tracker to use")
    label: ObjectClass = Field(default=ObjectClass.UNKNOWN, title="Object class")


class TrackStopCommand(_CommandBase):
    """Stop a single-object track."""

    kind: Literal["track_stop"] = "track_stop"
    track_id: str = Field(min_length=1, max_length=64, title="Track to stop")


Command = Annotated[ZoomCommand | PointCommand | TrackStartCommand | TrackStopCommand, Field(discriminator="kind")]
COMMAND_ADAPTER: TypeAdapter[Command] = TypeAdapter(Command)


class AckStatus(StrEnum):
    """What happened to a command."""

    ACCEPTED = "accepted"
    DONE = "done"
    REJECTED = "rejected"
    FAILED = "failed"


class CommandAck(Message):
    """The answer of the service that handled a command."""

    command_id: str = Field(min_length=1, max_length=128, title="Id of the command answered")
    kind: CommandKind = Field(title="Command kind")
    asset: str = Field(min_length=1, max_length=64, title="Asset")
    camera: str = Field(min_length=1, max_length=64, title="Camera")
    status: AckStatus = Field(title="Outcome")
    handled_by: str = Field(min_length=1, max_length=64, title="Service that handled it")
    reason: str | None = Field(default=None, max_length=1000, title="Why it was rejected or failed")
    track_id: str | None = Field(default=None, max_length=64, title="Track created by a start command")

    @classmethod
    def answer(
        cls,
        command_id: str,
        kind: CommandKind | str,
        asset: str,
        camera: str,
        status: AckStatus,
        handled_by: str,
        reason: str | None = None,
        track_id: str | None = None,
    ) -> CommandAck:
        """``handled_by``'s answer to command ``command_id`` on ``asset``/``camera`` (reason cut to 1000 characters)."""
        return cls(
            command_id=command_id,
            kind=CommandKind(kind),
            asset=asset,
            camera=camera,
            status=status,
            handled_by=handled_by,
            reason=None if reason is None else reason[:1000],
            track_id=track_id,
        )
