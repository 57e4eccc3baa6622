"""Analysis frames: a header (with the pose valid at capture time) and the image bytes, in one message.

Wire format of a frame message (binary, no base64)::

    b"INF1" | uint32 big-endian header length | header JSON (UTF-8) | image bytes (JPEG)
"""

from __future__ import annotations

import struct
from enum import StrEnum

from pydantic import AwareDatetime, Field

from shared.contracts.base import Message, Model
from shared.contracts.common import Pose

FRAME_MAGIC = b"INF1"
_LEN = struct.Struct(">I")
MAX_HEADER_BYTES = 64 * 1024


class FrameEncoding(StrEnum):
    """How the image bytes are encoded."""

    JPEG = "jpeg"
    PNG = "png"


class PoseQuality(StrEnum):
    """How good the pose attached to a frame is."""

    INTERPOLATED = "interpolated"
    EXTRAPOLATED = "extrapolated"
    STALE = "stale"
    MISSING = "missing"
    FIXED = "fixed"


class FrameRef(Model):
    """What identifies a frame and how to interpret its pixels: passed through by every analysis step."""

    asset: str = Field(min_length=1, max_length=64, title="Asset name")
    camera: str = Field(min_length=1, max_length=64, title="Camera name")
    seq: int = Field(ge=0, title="Frame sequence number per camera")
    capture_time: AwareDatetime = Field(title="When the frame was captured (UTC)")
    width: int = Field(gt=0, le=16384, title="Image width (px)")
    height: int = Field(gt=0, le=16384, title="Image height (px)")
    channels: int = Field(default=3, ge=1, le=4, title="1 for grey (thermal), 3 for colour")
    pose: Pose | None = Field(default=None, title="Camera pose interpolated to capture time")
    pose_quality: PoseQuality = Field(default=PoseQuality.MISSING, title="How the pose was obtained")
    pose_age_s: float | None = Field(default=None, ge=0, title="Distance in time to the nearest sample (s)")
    calibration: str | None = Field(default=None, max_length=128, title="Calibration id of the camera")


class FrameHeader(Message):
    """Header of one analysis frame."""

    frame: FrameRef = Field(title="The frame")
    encoding: FrameEncoding = Field(default=FrameEncoding.JPEG, title="Image encoding")


class FrameCodecError(ValueError):
    """A binary frame message that cannot be decoded."""


def encode_frame(header: FrameHeader, image: bytes) -> bytes:
    """Pack a header and the encoded image into one binary message."""
    head = header.to_json()
    return FRAME_MAGIC + _LEN.pack(len(head)) + head + image


def decode_frame(payload: bytes) -> tuple[FrameHeader, bytes]:
    """Unpack a binary frame message; raises :class:`FrameCodecError` or ``ValidationError``."""
    if len(payload) < 8 or payload[:4] != FRAME_MAGIC:
        raise FrameCodecError("not an INUS frame message (bad magic)")
    (size,) = _LEN.unpack_from(payload, 4)
    if size > MAX_HEADER_BYTES or 8 + size > len(payload):
        raise FrameCodecError(f"frame header length {size} exceeds the message")
    header = FrameHeader.from_json(payload[8 : 8 + size])
    image = payload[8 + size :]
    if not image:
        raise FrameCodecError("frame message has no image bytes")
    return header, image
