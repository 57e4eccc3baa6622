"""A camera on a gimbal on a platform: intrinsics with zoom, gimbal pointing, and the true pose at t."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from services.sim.world.platforms import PlatformState
from shared.geometry.camera import Distortion, Intrinsics
from shared.geometry.geodesy import LocalOrigin, geodetic_to_ned
from shared.geometry.projection import CameraPose
from shared.geometry.rotation import Attitude, camera_to_ned, gimbal_attitude

logger = logging.getLogger(__name__)

Modality = Literal["rgb", "thermal"]
PITCH_LIMITS_DEG = (-90.0, 20.0)


class CameraSpec(BaseModel):
    """A simulated camera's sensor and lens."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(title="Camera name", min_length=1, max_length=64)
    modality: Modality = Field("rgb", title="rgb or thermal")
    width: int = Field(1280, gt=0, le=8192, title="Image width (px)")
    height: int = Field(720, gt=0, le=8192, title="Image height (px)")
    hfov_deg: float = Field(72.0, gt=1.0, lt=150.0, title="Horizontal field of view at zoom 1 (deg)")
    k1: float = Field(-0.12, title="Radial distortion k1")
    k2: float = Field(0.05, title="Radial distortion k2")
    k3: float = Field(0.0, title="Radial distortion k3")
    p1: float = Field(4e-4, title="Decentering distortion p1")
    p2: float = Field(-3e-4, title="Decentering distortion p2")
    zoom_max: float = Field(10.0, ge=1.0, le=200.0, title="Largest zoom factor")
    fps: float = Field(10.0, gt=0.0, le=60.0, title="Frame rate (frames/s)")

    def intrinsics(self, zoom: float = 1.0) -> Intrinsics:
        """Interior orientation at ``zoom``."""
        d = Distortion(k1=self.k1, k2=self.k2, k3=self.k3, p1=self.p1, p2=self.p2)
        return Intrinsics.from_hfov(self.width, self.height, self.hfov_deg, d).zoomed(zoom)


UAV_RGB = CameraSpec(name="rgb")
MAST_THERMAL = CameraSpec(
    name="thermal",
    modality="thermal",
    width=640,
    height=512,
    hfov_deg=32.0,
    k1=-0.06,
    k2=0.01,
    p1=0.0,
    p2=0.0,
    zoom_max=4.0,
)


class Platform(Protocol):
    """Anything with a true state at time t."""

    def state_at(self, t: float) -> PlatformState:
        """True platform state at ``t``."""
        ...


@dataclass(frozen=True)
class Pointing:
    """Where the gimbal looks: fixed angles (stabilised, yaw relative to heading) or a WGS84 point."""

    yaw_deg: float = 0.0
    pitch_deg: float = -60.0
    target: tuple[float, float, float] | None = None
    """(lat, lon, h above the ellipsoid) to keep in the image centre, or None for fixed angles."""


@dataclass(frozen=True)
class CameraView:
    """Everything that fixes one rendered frame's geometry (true values)."""

    t: float
    pose: CameraPose
    intrinsics: Intrinsics
    platform: PlatformState
    gimbal: Attitude
    """Gimbal angles relative to the platform body (what the gimbal's encoders report)."""
    zoom: float


class CameraRig:
    """A camera on a stabilised gimbal on a platform, with zoom."""

    def __init__(self, platform: Platform, spec: CameraSpec, pointing: Pointing, zoom: float = 1.0) -> None:
        self.platform = platform
        self.spec = spec
        self.pointing = pointing
        self.zoom = 1.0
        self.set_zoom(zoom)

    def set_zoom(self, zoom: float) -> float:
        """Set the zoom, clamped to [1, zoom_max]; returns the value applied."""
        self.zoom = float(min(max(zoom, 1.0), self.spec.zoom_max))
        return self.zoom

    def point_at(self, lat: float, lon: float, h: float) -> None:
        """Keep a WGS84 point (ellipsoidal height) in the image centre."""
        self.pointing = Pointing(target=(lat, lon, h))

    def view_at(self, t: float) -> CameraView:
        """The true camera pose and intrinsics at time ``t``."""
        st = self.platform.state_at(t)
        if self.pointing.target is None:
            r = camera_to_ned(st.attitude, Attitude(self.pointing.yaw_deg, self.pointing.pitch_deg, 0.0), "heading")
        else:
            lat, lon, h = self.pointing.target
            n, e, d = geodetic_to_ned(lat, lon, h, LocalOrigin(st.lat, st.lon, st.h))[0]
            pitch = float(np.clip(math.degrees(math.atan2(-d, math.hypot(n, e))), *PITCH_LIMITS_DEG))
            r = camera_to_ned(st.attitude, Attitude(math.degrees(math.atan2(e, n)), pitch, 0.0), "earth")
        pose = CameraPose(st.lat, st.lon, st.h, r)
        return CameraView(
            t=t,
            pose=pose,
            intrinsics=self.spec.intrinsics(self.zoom),
            platform=st,
            gimbal=gimbal_attitude(st.attitude, r, "platform"),
            zoom=self.zoom,
        )
