"""Typed configuration of the detection service (env prefix ``INUS_DETECTION_``, nested with ``__``)."""

from __future__ import annotations

import logging
import re
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from services.detection.slicing import SlicingConfig
from shared.contracts.common import ObjectClass

logger = logging.getLogger(__name__)

_CAMERA = re.compile(r"^[A-Za-z0-9_-]{1,64}/[A-Za-z0-9_-]{1,64}$")

Polygon = list[tuple[float, float]]


class CameraDetection(BaseModel):
    """How one camera's frames are analysed."""

    model_config = ConfigDict(extra="forbid")

    detector: str | None = Field(
        default=None, title="Detector name (thermal, rgb, obia, PATH.onnx, PATH.yaml); None: by frame kind"
    )
    classes: list[ObjectClass] | None = Field(default=None, title="Platform classes to publish (None: all)")
    score_threshold: float | None = Field(
        default=None, ge=0.0, le=1.0, title="Publish only detections scoring at least this (on top of the detector's)"
    )
    include: list[Polygon] = Field(
        default_factory=list, title="Regions (polygons, x y normalised to [0, 1]) a box centre must lie in"
    )
    exclude: list[Polygon] = Field(
        default_factory=list, title="Regions (polygons, x y normalised to [0, 1]) whose boxes are dropped"
    )
    slicing: SlicingConfig | None = Field(
        default=None, title="Sliced inference for high-resolution frames (tiles, overlap, full-frame pass); None: off"
    )

    @field_validator("include", "exclude")
    @classmethod
    def _polygons(cls, value: list[Polygon]) -> list[Polygon]:
        for polygon in value:
            if len(polygon) < 3:
                raise ValueError("a region polygon needs at least 3 points")
        return value


class DetectionSettings(BaseSettings):
    """What one detection worker does; several workers share the frames (MQTT v5 shared subscription)."""

    model_config = SettingsConfigDict(
        env_prefix="INUS_DETECTION_", env_nested_delimiter="__", extra="forbid", populate_by_name=True
    )

    instance: str = Field(default="0", pattern=r"^[A-Za-z0-9_-]{1,64}$", title="Instance name (presence topic)")
    share_group: str = Field(default="detection", pattern=r"^[A-Za-z0-9_-]{1,64}$", title="Shared subscription group")
    cameras: dict[str, CameraDetection] = Field(
        default_factory=dict, title="Per-camera settings keyed asset/camera (others use the default)"
    )
    default: CameraDetection = Field(default_factory=CameraDetection, title="Settings of cameras not listed")
    max_age_s: float = Field(
        default=1.0, gt=0, le=3600, title="Staleness budget: skip frames captured longer ago than this (s)"
    )
    batch_size: int = Field(default=4, ge=1, le=64, title="Most waiting frames run as one batch")
    queue_size: int = Field(default=8, ge=1, le=1000, title="Frames waiting at most (the oldest are dropped)")
    frames_per_camera: int = Field(
        default=1,
        ge=1,
        le=1000,
        title="Frames of one camera waiting at most: a newer one supersedes the oldest (the tracker bridges the gap)",
    )
    models_dir: Path | None = Field(default=None, title="Folder of the platform's models (default: models/)")
    threads: int | None = Field(default=None, ge=1, title="onnxruntime threads per model (default: all cores)")
    reload_check_s: float = Field(
        default=2.0, ge=0, le=3600, title="Look for changed model files this often (s) and reload them; 0: never"
    )

    @field_validator("cameras")
    @classmethod
    def _camera_names(cls, value: dict[str, CameraDetection]) -> dict[str, CameraDetection]:
        bad = [name for name in value if not _CAMERA.match(name)]
        if bad:
            raise ValueError(f"cameras must be keyed asset/camera, got {bad}")
        return value

    def camera(self, asset: str, camera: str) -> CameraDetection:
        """The settings of ``asset/camera``."""
        return self.cameras.get(f"{asset}/{camera}", self.default)
