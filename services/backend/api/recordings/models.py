"""Request and response models of the recordings routes."""

from __future__ import annotations

from typing import Literal, Self

from pydantic import AwareDatetime, Field, model_validator

from services.backend.api.common import StrictModel


class RangeQuery(StrictModel):
    """A time range of a camera."""

    start: AwareDatetime = Field(title="From this capture time (ISO 8601 with zone)")
    end: AwareDatetime = Field(title="Until this capture time (exclusive)")

    @model_validator(mode="after")
    def _range(self) -> Self:
        if self.end <= self.start:
            raise ValueError("end must be after start")
        return self


class ClipQuery(RangeQuery):
    """A clip of a camera."""

    format: Literal["ts", "mp4"] = Field(
        default="ts", title="ts: MPEG-TS with the KLV (STANAG 4609); mp4: the video alone"
    )


class Segment(StrictModel):
    """One recorded segment, as a replay timeline shows it."""

    start: AwareDatetime = Field(title="Capture time of its first frame")
    end: AwareDatetime = Field(title="Capture time just after its last frame")
    frames: int = Field(title="Video frames")
    bytes: int = Field(title="Size (bytes)")
    held: bool = Field(title="Overlaps an object event (kept longer)")


class SegmentList(StrictModel):
    """A camera's recorded segments in a range, oldest first (gaps between them: nothing recorded)."""

    asset: str = Field(title="Asset")
    camera: str = Field(title="Camera")
    items: list[Segment] = Field(title="Segments")
