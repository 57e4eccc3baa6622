"""Configuration of the simulated harbour: origin, scene contents, sea, LiDARs, USVs and pose noise."""

from __future__ import annotations

import logging
from enum import StrEnum
from typing import Annotated

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

logger = logging.getLogger(__name__)

VLP16_ANGLES_DEG: tuple[float, ...] = tuple(float(a) for a in range(-15, 16, 2))
"""Velodyne VLP-16: 16 beams from -15 to +15 degrees, 2 degrees apart."""
HDL32_ANGLES_DEG: tuple[float, ...] = tuple(round(-30.67 + 4 * k / 3, 2) for k in range(32))
"""Velodyne HDL-32E: 32 beams from -30.67 to +10.67 degrees, 4/3 degree apart."""


def _ordered(bounds: tuple[float, float]) -> tuple[float, float]:
    if not 0 <= bounds[0] <= bounds[1]:
        raise ValueError(f"a range needs 0 <= low <= high, got {bounds}")
    return bounds


Range = Annotated[tuple[float, float], AfterValidator(_ordered)]
"""A (low, high) range of non-negative values."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SeaState(StrEnum):
    """Named sea states; each sets wave height, period and sea-clutter defaults (see :data:`SEA_PRESETS`)."""

    CALM = "calm"
    SLIGHT = "slight"
    CHOPPY = "choppy"


class SeaPreset(_Model):
    """Defaults a sea state stands for."""

    significant_wave_height_m: float = Field(title="Significant wave height (m)", ge=0)
    peak_period_s: float = Field(title="Peak wave period (s)", gt=0)
    clutter_fraction: float = Field(title="Fraction of water hits that return", ge=0, le=1)
    clutter_elevation_sigma_m: float = Field(title="Sigma of a clutter return's height above the surface (m)", ge=0)


SEA_PRESETS: dict[SeaState, SeaPreset] = {
    SeaState.CALM: SeaPreset(
        significant_wave_height_m=0.08, peak_period_s=1.8, clutter_fraction=0.01, clutter_elevation_sigma_m=0.03
    ),
    SeaState.SLIGHT: SeaPreset(
        significant_wave_height_m=0.3, peak_period_s=2.5, clutter_fraction=0.03, clutter_elevation_sigma_m=0.08
    ),
    SeaState.CHOPPY: SeaPreset(
        significant_wave_height_m=0.8, peak_period_s=3.2, clutter_fraction=0.08, clutter_elevation_sigma_m=0.2
    ),
}


class SeaConfig(_Model):
    """The sea surface: a sum of directional waves; unset fields take the sea state's preset."""

    state: SeaState = Field(SeaState.CALM, title="Sea state")
    significant_wave_height_m: float | None = Field(None, title="Significant wave height override (m)", ge=0)
    peak_period_s: float | None = Field(None, title="Peak wave period override (s)", gt=0)
    direction_deg: float | None = Field(None, title="Direction the waves travel to, compass deg (None: random)")
    components: int = Field(6, title="Number of wave components", ge=1, le=32)
    clutter_fraction: float | None = Field(None, title="Fraction of water hits that return override", ge=0, le=1)
    clutter_elevation_sigma_m: float | None = Field(None, title="Clutter height sigma override (m)", ge=0)
    grid_spacing_m: float = Field(2.0, title="Spacing of the sea-surface mesh around each LiDAR (m)", gt=0.1)

    def preset(self) -> SeaPreset:
        """The effective wave and clutter figures: the state's preset with the overrides applied."""
        base = SEA_PRESETS[self.state]
        return SeaPreset(
            significant_wave_height_m=_pick(self.significant_wave_height_m, base.significant_wave_height_m),
            peak_period_s=_pick(self.peak_period_s, base.peak_period_s),
            clutter_fraction=_pick(self.clutter_fraction, base.clutter_fraction),
            clutter_elevation_sigma_m=_pick(self.clutter_elevation_sigma_m, base.clutter_elevation_sigma_m),
        )


def _pick(value: float | None, default: float) -> float:
    return default if value is None else value


class LidarModel(StrEnum):
    """LiDAR beam layouts: presets of vertical angles, or custom ones."""

    VLP16 = "vlp16"
    HDL32 = "hdl32"
    CUSTOM = "custom"


class LidarConfig(_Model):
    """A multi-beam rotating LiDAR and its mounting on the USV."""

    model: LidarModel = Field(LidarModel.HDL32, title="Beam layout preset")
    vertical_angles_deg: tuple[float, ...] | None = Field(
        None, title="Beam elevations (deg); required for custom, overrides a preset", min_length=1
    )
    azimuth_resolution_deg: float = Field(0.2, title="Azimuth step between firings (deg)", gt=0.01, le=10)
    min_range_m: float = Field(1.0, title="Minimum range (m)", ge=0)
    max_range_m: float = Field(100.0, title="Maximum range (m)", gt=1)
    range_noise_m: float = Field(0.02, title="Range noise sigma (m)", ge=0)
    dropout: float = Field(0.01, title="Probability that any return is lost", ge=0, lt=1)
    min_return: float = Field(
        0.01, title="Weakest detectable return: reflectivity x cos(incidence) x (max_range/range)^2", ge=0
    )
    intensity_noise: float = Field(0.02, title="Intensity noise sigma", ge=0)
    mount_height_m: float = Field(1.3, title="LiDAR height above the waterline (m)", gt=0)
    mount_forward_m: float = Field(0.0, title="LiDAR position forward of the hull reference point (m)")

    @model_validator(mode="after")
    def _check(self) -> LidarConfig:
        if self.model == LidarModel.CUSTOM and self.vertical_angles_deg is None:
            raise ValueError("a custom LiDAR needs vertical_angles_deg")
        if self.min_range_m >= self.max_range_m:
            raise ValueError("min_range_m must be below max_range_m")
        if any(abs(a) >= 90 for a in self.vertical_angles_deg or ()):
            raise ValueError("vertical angles must lie strictly between -90 and 90 degrees")
        return self

    def angles_deg(self) -> tuple[float, ...]:
        """The beam elevations in degrees."""
        if self.vertical_angles_deg is not None:
            return self.vertical_angles_deg
        return VLP16_ANGLES_DEG if self.model == LidarModel.VLP16 else HDL32_ANGLES_DEG


class UsvConfig(_Model):
    """One USV: hull, motion and LiDAR."""

    name: str = Field(title="Asset name", pattern=r"^[A-Za-z0-9_-]{1,64}$")
    hull_length_m: float | None = Field(None, title="Hull length (m); None: random in 2-4 m", ge=1.5, le=6)
    speed_m_s: Range = Field((0.5, 2.5), title="Speed range the path speed is drawn from (m/s)")
    lidar: LidarConfig = Field(default_factory=LidarConfig, title="LiDAR")


class PoseNoiseConfig(_Model):
    """Noise of the GNSS/IMU pose a USV reports (white, independent per scan)."""

    position_sigma_m: float = Field(0.5, title="Horizontal position sigma per axis (m)", ge=0)
    altitude_sigma_m: float = Field(0.8, title="Vertical position sigma (m)", ge=0)
    heading_sigma_deg: float = Field(0.5, title="Heading sigma (deg)", ge=0)
    attitude_sigma_deg: float = Field(0.1, title="Pitch and roll sigma (deg)", ge=0)
    velocity_sigma_m_s: float = Field(0.05, title="Velocity sigma per axis (m/s)", ge=0)


class ObstacleMix(_Model):
    """How many obstacles of each kind, and how fast the boats move."""

    buoys: int = Field(6, title="Number of buoys", ge=0, le=200)
    small_boats: int = Field(5, title="Number of small boats (3-8 m)", ge=0, le=200)
    vessels: int = Field(2, title="Number of larger vessels (15-60 m)", ge=0, le=50)
    small_boat_speed_m_s: Range = Field((0.0, 5.0), title="Small-boat speed range (m/s)")
    vessel_speed_m_s: Range = Field((0.0, 2.0), title="Vessel speed range (m/s)")
    moving_fraction: float = Field(0.6, title="Fraction of boats and vessels under way", ge=0, le=1)


class SceneConfig(_Model):
    """Where the harbour is and what it holds."""

    origin_lat_deg: float = Field(43.2951, title="Latitude of the local ENU origin (deg)", ge=-90, le=90)
    origin_lon_deg: float = Field(5.3690, title="Longitude of the local ENU origin (deg)", ge=-180, le=180)
    origin_alt_m: float = Field(0.0, title="Ellipsoidal height of the mean water surface at the origin (m)")
    obstacles: ObstacleMix = Field(default_factory=ObstacleMix, title="Obstacles")
    area_radius_m: float = Field(90.0, title="Obstacles lie within this radius of the USV pair's midpoint (m)", gt=10)
    usv_separation_m: Range = Field((15.0, 60.0), title="Range of the distance between the USVs (m)")
    quay: bool = Field(True, title="Whether a quay, coastline and pier bound the harbour")
    quay_distance_m: Range = Field(
        (60.0, 140.0), title="Range of the distance from the USV pair's midpoint to the quay (m)"
    )


class HarbourConfig(_Model):
    """The whole simulated harbour."""

    scene: SceneConfig = Field(default_factory=SceneConfig, title="Scene")
    sea: SeaConfig = Field(default_factory=SeaConfig, title="Sea")
    usvs: tuple[UsvConfig, UsvConfig] = Field((UsvConfig(name="usv_a"), UsvConfig(name="usv_b")), title="The two USVs")
    pose_noise: PoseNoiseConfig = Field(default_factory=PoseNoiseConfig, title="Reported-pose noise")

    @model_validator(mode="after")
    def _names(self) -> HarbourConfig:
        if self.usvs[0].name == self.usvs[1].name:
            raise ValueError("the two USVs need distinct names")
        return self
