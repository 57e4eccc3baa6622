"""The simulated cameras: which platform, sensor, pointing and zoom each named asset/camera has."""

from __future__ import annotations

import logging
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from services.sim.world.platforms import MastConfig, MastPlatform, UavFlightConfig, UavPlatform
from services.sim.world.rig import MAST_THERMAL, UAV_RGB, CameraRig, CameraSpec, Platform, Pointing
from services.sim.world.scene import World

logger = logging.getLogger(__name__)


class SimCamera(BaseModel):
    """One simulated camera on its platform."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    asset: str = Field(title="Asset name", min_length=1, max_length=64)
    platform: Literal["uav", "mast"] = Field(title="Platform kind")
    spec: CameraSpec = Field(title="Sensor and lens")
    flight: UavFlightConfig = Field(default_factory=UavFlightConfig, title="Flight plan (UAV)")
    mast: MastConfig = Field(default_factory=MastConfig, title="Mast (fixed camera)")
    gimbal_yaw_deg: float = Field(0.0, title="Gimbal yaw from the platform heading (deg)")
    gimbal_pitch_deg: float = Field(-60.0, ge=-90.0, le=20.0, title="Gimbal pitch from the horizon (deg)")
    zoom: float = Field(1.0, ge=1.0, title="Initial zoom")

    @property
    def key(self) -> str:
        """``asset/camera``."""
        return f"{self.asset}/{self.spec.name}"


PRESETS: dict[str, SimCamera] = {
    c.key: c
    for c in (
        SimCamera(
            asset="uav1", platform="uav", spec=UAV_RGB, flight=UavFlightConfig(altitude_m=100.0), gimbal_pitch_deg=-60.0
        ),
        SimCamera(
            asset="uav2",
            platform="uav",
            spec=UAV_RGB,
            flight=UavFlightConfig(pattern="orbit", altitude_m=70.0, orbit_radius_m=160.0, speed_mps=8.0),
            gimbal_yaw_deg=90.0,
            gimbal_pitch_deg=-35.0,
        ),
        SimCamera(asset="mast1", platform="mast", spec=MAST_THERMAL, gimbal_pitch_deg=-7.0),
    )
}
"""Named cameras (``asset/camera``): a survey UAV, an orbiting UAV (oblique, near targets), the thermal mast."""


def resolve(key: str) -> SimCamera:
    """The preset called ``key`` (``asset/camera``); KeyError names the known ones."""
    try:
        return PRESETS[key]
    except KeyError:
        raise KeyError(f"unknown simulated camera {key!r}; known: {', '.join(sorted(PRESETS))}") from None


def build_rig(world: World, cam: SimCamera, seed: int = 0) -> CameraRig:
    """The camera rig of a preset in ``world``."""
    platform: Platform = (
        UavPlatform(world, cam.flight, seed) if cam.platform == "uav" else MastPlatform(world, cam.mast, seed)
    )
    return CameraRig(platform, cam.spec, Pointing(cam.gimbal_yaw_deg, cam.gimbal_pitch_deg), cam.zoom)
