"""Single-object track updates (the officer's box followed by an OpenCV tracker)."""

from __future__ import annotations

from enum import StrEnum

from pydantic import Field

from shared.contracts.base import Message
from shared.contracts.common import BBox, ObjectClass
from shared.contracts.frames import FrameRef


class TrackerKind(StrEnum):
    """The single-object trackers the platform offers."""

    CSRT = "CSRT"
    KCF = "KCF"
    MIL = "MIL"
    BOOSTING = "Boosting"
    MEDIANFLOW = "MedianFlow"
    MOSSE = "MOSSE"
    TLD = "TLD"
    GOTURN = "GOTURN"
    DASIAMRPN = "DaSiamRPN"
    NANO = "Nano"
    VIT = "ViT"


class TrackState(StrEnum):
    """Lifecycle of a single-object track."""

    STARTED = "started"
    TRACKING = "tracking"
    LOST = "lost"
    REACQUIRED = "reacquired"
    STOPPED = "stopped"


class TrackUpdate(Message):
    """The state of one single-object track after one frame."""

    track_id: str = Field(min_length=1, max_length=64, title="Track id")
    frame: FrameRef = Field(title="The frame this update belongs to")
    tracker: TrackerKind = Field(title="Tracker in use")
    label: ObjectClass = Field(default=ObjectClass.UNKNOWN, title="Object class given by the officer")
    state: TrackState = Field(title="Track state")
    box: BBox | None = Field(default=None, title="Tracked box (None when lost or stopped)")
    confidence: float | None = Field(default=None, ge=0, le=1, title="Tracker confidence, when it gives one")
    command_id: str | None = Field(default=None, max_length=128, title="The start command that created it")
    reason: str | None = Field(default=None, max_length=500, title="Why the track was lost or stopped")
