"""Per-frame detections, with the frame reference passed through."""

from __future__ import annotations

from pydantic import Field

from shared.contracts.base import Message, Model
from shared.contracts.common import BBox, ObjectClass
from shared.contracts.frames import FrameRef


class Detection(Model):
    """One detected object in image coordinates."""

    box: BBox = Field(title="Bounding box (px)")
    label: ObjectClass = Field(title="Platform class")
    class_name: str = Field(default="", max_length=64, title="Detector's own class name")
    score: float = Field(ge=0, le=1, title="Confidence")
    track_id: str | None = Field(default=None, max_length=64, title="Multi-object track id, once assigned")


class Detections(Message):
    """All detections of one frame by one detector."""

    frame: FrameRef = Field(title="The frame the detections belong to")
    detector: str = Field(min_length=1, max_length=64, title="Detector name")
    detections: list[Detection] = Field(default_factory=list, max_length=2000, title="Detected objects")
    inference_ms: float | None = Field(default=None, ge=0, title="Inference time (ms)")
