"""Recorded video: the segments a camera's recorder closed (or removed), and a camera's recording state."""

from __future__ import annotations

from enum import StrEnum

from pydantic import AwareDatetime, Field

from shared.contracts.base import Message

SEGMENT_PATH = r"^[A-Za-z0-9_-]{1,64}/[A-Za-z0-9_-]{1,64}/\d{8}/\d{8}T\d{9}Z-\d{8}T\d{9}Z\.ts$"
"""A segment's path under the recordings folder: ``asset/camera/YYYYMMDD/START-END.ts`` (UTC, milliseconds)."""


class RecordingState(StrEnum):
    """What a camera's recorder does now."""

    RECORDING = "recording"
    PAUSED = "paused"
    """Not writing for now: no stream, waiting for a keyframe, or the disk was too slow and units were dropped."""
    DISK_LOW = "disk_low"
    """Stopped: the disk's free share fell below the floor, or a write found it full; it starts again with room."""
    ERROR = "error"
    """Stopped: a write failed for another reason (permissions, a read-only disk); retried."""


class SegmentChange(StrEnum):
    """What happened to a segment."""

    CLOSED = "closed"
    REMOVED = "removed"


class RecordingSegment(Message):
    """One closed MPEG-TS segment of a camera (H.264 remuxed as received, with its KLV), or its removal by
    retention; ``id`` is ``{path}:{change}``, so announcing it again stores nothing new."""

    asset: str = Field(min_length=1, max_length=64, title="Asset")
    camera: str = Field(min_length=1, max_length=64, title="Camera")
    change: SegmentChange = Field(title="closed (written and announced) or removed (deleted by retention)")
    path: str = Field(pattern=SEGMENT_PATH, max_length=200, title="Path under the recordings folder")
    start: AwareDatetime = Field(title="Capture time of the segment's first frame (a keyframe, UTC)")
    end: AwareDatetime = Field(title="Capture time just after its last frame (UTC)")
    frames: int = Field(ge=0, title="Video access units written")
    klv_units: int = Field(ge=0, title="KLV units written")
    bytes: int = Field(ge=0, title="File size (bytes)")
    url: str | None = Field(
        default=None, pattern=r"^https?://", max_length=500, title="Where ingest serves the file (None: not served)"
    )
    held: bool = Field(default=False, title="Overlaps an object event: kept for the event retention")
