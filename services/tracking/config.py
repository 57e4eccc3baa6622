"""Typed configuration of the tracking service (env prefix ``INUS_TRACKING_``, nested with ``__``)."""

from __future__ import annotations

import logging
import re
import zlib

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from services.tracking.mot import MotConfig
from services.tracking.single import SingleTrackingConfig
from services.tracking.trackers import TrackerModels
from shared.staleness import budget_field

logger = logging.getLogger(__name__)

_CAMERA = re.compile(r"^[A-Za-z0-9_-]{1,64}/[A-Za-z0-9_-]{1,64}$")


class TrackingSettings(BaseSettings):
    """What one tracking instance serves and how it tracks."""

    model_config = SettingsConfigDict(
        env_prefix="INUS_TRACKING_", env_nested_delimiter="__", extra="forbid", populate_by_name=True
    )

    instance: str = Field(default="0", pattern=r"^[A-Za-z0-9_-]{1,64}$", title="Instance name (presence topic)")
    staleness_budget_s: float = budget_field(2.0, "frames and detections")
    cameras: list[str] = Field(
        default_factory=list, title="Cameras served, as asset/camera (empty: every camera of this partition)"
    )
    partitions: int = Field(default=1, ge=1, le=1024, title="Instances sharing the cameras by hash")
    partition: int = Field(default=0, ge=0, title="This instance's share, 0 .. partitions-1")
    single: SingleTrackingConfig = Field(default_factory=SingleTrackingConfig, title="Single-object tracking")
    models: TrackerModels = Field(default_factory=TrackerModels, title="Model files of the DNN trackers")
    mot: MotConfig = Field(default_factory=MotConfig, title="Multi-object tracking of detections (track ids)")
    frame_memory: int = Field(
        default=8, ge=1, le=200, title="Recent frames kept per camera, for the MOT's camera-motion estimate"
    )

    @model_validator(mode="after")
    def _check(self) -> TrackingSettings:
        if self.partition >= self.partitions:
            raise ValueError(f"partition {self.partition} must be below partitions {self.partitions}")
        bad = [c for c in self.cameras if not _CAMERA.match(c)]
        if bad:
            raise ValueError(f"cameras must be written asset/camera, got {bad}")
        if self.cameras and self.partitions > 1:
            raise ValueError("give either an explicit camera list or hash partitions, not both")
        return self

    def serves(self, asset: str, camera: str) -> bool:
        """Whether this instance owns ``asset/camera``: listed, or hashed onto this partition."""
        name = f"{asset}/{camera}"
        if self.cameras:
            return name in self.cameras
        return zlib.crc32(name.encode()) % self.partitions == self.partition
