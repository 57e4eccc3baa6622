"""Localized fixes: an object's image position turned into WGS84 and UTM, with its uncertainty."""

from __future__ import annotations

from enum import StrEnum

from pydantic import AwareDatetime, Field

from shared.contracts.base import Message, Model
from shared.contracts.common import BBox, GeoPosition, ObjectClass, UtmPosition


class FixSource(StrEnum):
    """What the fix was computed from."""

    DETECTION = "detection"
    TRACK = "track"


class Uncertainty(Model):
    """Error estimate of a fix: 90% circular and linear errors and the 1-sigma horizontal ellipse."""

    ce90_m: float = Field(ge=0, title="Horizontal circular error, 90% (m)")
    le90_m: float = Field(ge=0, title="Vertical linear error, 90% (m)")
    ellipse_major_m: float = Field(ge=0, title="1-sigma ellipse semi-major axis (m)")
    ellipse_minor_m: float = Field(ge=0, title="1-sigma ellipse semi-minor axis (m)")
    ellipse_azimuth_deg: float = Field(ge=-360, le=360, title="Azimuth of the major axis from true north (deg)")


class LocalizedObject(Message):
    """One object's position on the ground at one frame, with speed and heading once known."""

    source: FixSource = Field(title="Detection or single-object track")
    object_id: str = Field(min_length=1, max_length=128, title="Track id, or the detection's own id")
    tracked: bool = Field(
        default=False, title="object_id is a track id that stays the same from frame to frame (else one detection's)"
    )
    asset: str = Field(min_length=1, max_length=64, title="Asset that saw it")
    camera: str = Field(min_length=1, max_length=64, title="Camera that saw it")
    frame_seq: int = Field(ge=0, title="Frame sequence number")
    capture_time: AwareDatetime = Field(title="Capture time of the frame (UTC)")
    label: ObjectClass = Field(title="Object class")
    score: float = Field(ge=0, le=1, title="Detection or tracker confidence")
    box: BBox = Field(title="Box in the image (px)")
    position: GeoPosition = Field(title="WGS84 position on the ground")
    utm: UtmPosition = Field(title="UTM position")
    uncertainty: Uncertainty = Field(title="Error estimate")
    speed_mps: float | None = Field(default=None, ge=0, le=200, title="Speed over ground (m/s)")
    heading_deg: float | None = Field(default=None, ge=0, lt=360, title="Heading from true north (deg)")
    speed_sigma_mps: float | None = Field(default=None, ge=0, title="1-sigma speed error (m/s)")
    heading_sigma_deg: float | None = Field(default=None, ge=0, le=180, title="1-sigma heading error (deg)")
    speed_differenced_mps: float | None = Field(
        default=None, ge=0, le=200, title="Speed by the paper's one-second differencing (m/s)"
    )
    heading_differenced_deg: float | None = Field(
        default=None, ge=0, lt=360, title="Heading by the paper's one-second differencing (deg)"
    )
