"""Camera platforms: a UAV on a survey (lawnmower) or orbit path and a fixed mast; pure functions of t."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from services.sim.world.paths import Loop, Motion, fillet_polygon, plan_motion
from services.sim.world.scene import World
from shared.geometry.rotation import Attitude

logger = logging.getLogger(__name__)

GRAVITY = 9.80665
DRAG_TILT_PER_MPS = 0.086
"""Forward tilt of a multirotor per m/s of airspeed (rad/s^2 per m/s): about 6 deg at 12 m/s."""


class UavFlightConfig(BaseModel):
    """Flight plan of a simulated UAV (map frame, metres)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    pattern: Literal["lawnmower", "orbit"] = Field("lawnmower", title="Survey lawnmower or orbit")
    altitude_m: float = Field(100.0, ge=60.0, le=150.0, title="Flight height above the origin's ground (m)")
    speed_mps: float = Field(10.0, gt=1.0, le=25.0, title="Cruise ground speed (m/s)")
    centre_x_m: float = Field(0.0, title="Pattern centre, map east (m)")
    centre_y_m: float = Field(0.0, title="Pattern centre, map north (m)")
    orbit_radius_m: float = Field(180.0, gt=20.0, title="Orbit radius (m)")
    orbit_clockwise: bool = Field(True, title="Orbit clockwise seen from above")
    survey_width_m: float = Field(500.0, gt=50.0, title="Survey extent along the legs (m)")
    survey_height_m: float = Field(400.0, gt=50.0, title="Survey extent across the legs (m)")
    leg_spacing_m: float = Field(100.0, gt=20.0, title="Distance between survey legs (m)")
    turbulence_deg: float = Field(0.6, ge=0.0, le=10.0, title="Amplitude of attitude wobble (deg)")


class MastConfig(BaseModel):
    """A fixed camera mast (map frame)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    x_m: float | None = Field(None, title="Mast map east (m); the layout's mast site if None")
    y_m: float | None = Field(None, title="Mast map north (m); the layout's mast site if None")
    height_m: float = Field(12.0, gt=1.0, le=100.0, title="Camera height above the ground (m)")
    heading_deg: float | None = Field(None, title="Platform heading (deg from true north); towards the origin if None")
    sway_deg: float = Field(0.02, ge=0.0, le=2.0, title="Amplitude of wind sway (deg)")


@dataclass(frozen=True)
class PlatformState:
    """Where a platform is and how it is oriented at one instant (true values)."""

    t: float
    lat: float
    lon: float
    h: float
    """Height above the WGS84 ellipsoid (m)."""
    x: float
    y: float
    attitude: Attitude
    velocity_ned: tuple[float, float, float]
    home_h: float
    """Ellipsoidal height of the take-off point / mast foot (m)."""


class Wobble:
    """Smooth deterministic attitude noise per axis (yaw, pitch, roll): three sines of seeded periods."""

    def __init__(self, seed: int, amplitude_deg: float) -> None:
        rng = np.random.default_rng([seed, 77])
        self.periods = rng.uniform(1.5, 12.0, (3, 3))
        self.phases = rng.uniform(0.0, 2 * np.pi, (3, 3))
        self.amplitude = amplitude_deg

    def at(self, t: float) -> tuple[float, float, float]:
        """(yaw, pitch, roll) offsets in degrees at time ``t``."""
        w = self.amplitude / 1.8 * np.sin(2 * np.pi * t / self.periods + self.phases).sum(axis=1)
        return float(w[0]), float(w[1]), float(w[2])


class UavPlatform:
    """A multirotor flying a closed pattern at constant height; attitude follows its accelerations."""

    def __init__(self, world: World, cfg: UavFlightConfig, seed: int = 0) -> None:
        self.world = world
        self.cfg = cfg
        self.seed = seed
        self.loop = _flight_loop(cfg)
        self.motion: Motion = plan_motion(self.loop, cfg.speed_mps, 1.5, 1.5, 2.5)
        self.home_h = float(world.ground_height(world.cfg.origin_lat, world.cfg.origin_lon))
        self._kappa = self.loop.curvature(10.0)
        self._wobble = Wobble(seed, cfg.turbulence_deg)

    def _kinematics(self, t: float) -> tuple[np.ndarray, np.ndarray, float]:
        p, d = self.loop.at(self.motion.s_at(t))
        return p[0], d[0], float(self.motion.speed_at(t))

    def state_at(self, t: float) -> PlatformState:
        """True position, attitude and velocity at time ``t``."""
        p, d, v = self._kinematics(t)
        dt = 0.5
        v_next, v_prev = self._kinematics(t + dt)[2], self._kinematics(t - dt)[2]
        a_long = (v_next - v_prev) / (2 * dt)
        s = float(self.motion.s_at(t)) % self.loop.length
        kappa = float(self._kappa[int(s / self.loop.ds) % len(self._kappa)])
        a_lat_right = -v * v * kappa
        frame = self.world.frame
        gamma = math.radians(float(frame.convergence_deg(p[0], p[1])))
        azimuth = math.atan2(d[0], d[1]) + gamma
        w_yaw, w_pitch, w_roll = self._wobble.at(t)
        yaw = math.degrees(azimuth) + w_yaw
        pitch = -math.degrees(math.atan((a_long + DRAG_TILT_PER_MPS * v) / GRAVITY)) + w_pitch
        roll = math.degrees(math.atan(a_lat_right / GRAVITY)) + w_roll
        lat, lon = frame.to_geodetic(p[0], p[1])
        h = self.home_h + self.cfg.altitude_m + 0.3 * math.sin(2 * math.pi * t / 9.0)
        vd = -0.3 * 2 * math.pi / 9.0 * math.cos(2 * math.pi * t / 9.0)
        return PlatformState(
            t=t,
            lat=float(lat),
            lon=float(lon),
            h=h,
            x=float(p[0]),
            y=float(p[1]),
            attitude=Attitude((yaw + 180.0) % 360.0 - 180.0, pitch, roll),
            velocity_ned=(v * math.cos(azimuth), v * math.sin(azimuth), vd),
            home_h=self.home_h,
        )


def _flight_loop(cfg: UavFlightConfig) -> Loop:
    cx, cy = cfg.centre_x_m, cfg.centre_y_m
    if cfg.pattern == "orbit":
        n = max(64, int(2 * math.pi * cfg.orbit_radius_m / 2.0))
        a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
        if cfg.orbit_clockwise:
            a = -a
        pts = np.column_stack([cx + cfg.orbit_radius_m * np.cos(a), cy + cfg.orbit_radius_m * np.sin(a)])
        return Loop.from_points(pts, 1.0)
    legs = max(2, 2 * round(cfg.survey_height_m / cfg.leg_spacing_m / 2))
    spacing = cfg.survey_height_m / (legs - 1)
    w = cfg.survey_width_m / 2
    y0 = cy - cfg.survey_height_m / 2
    verts: list[tuple[float, float]] = []
    for i in range(legs):
        y = y0 + i * spacing
        xs = (cx - w, cx + w) if i % 2 == 0 else (cx + w, cx - w)
        verts += [(xs[0], y), (xs[1], y)]
    back = cx - w - spacing
    verts += [(back, y0 + (legs - 1) * spacing), (back, y0)]
    return Loop.from_points(fillet_polygon(np.array(verts), spacing / 2.0, 1.0), 1.0)


class MastPlatform:
    """A fixed, levelled mast; only a faint wind sway moves it."""

    def __init__(self, world: World, cfg: MastConfig, seed: int = 0) -> None:
        self.world = world
        self.cfg = cfg
        self.seed = seed
        self._wobble = Wobble(seed, cfg.sway_deg)
        mx, my = world.layout.mast_xy
        self.x = cfg.x_m if cfg.x_m is not None else mx
        self.y = cfg.y_m if cfg.y_m is not None else my
        lat, lon = world.frame.to_geodetic(self.x, self.y)
        self.lat, self.lon = float(lat), float(lon)
        self.home_h = float(world.ground_height(self.lat, self.lon))
        if cfg.heading_deg is not None:
            self.heading = cfg.heading_deg
        else:
            gamma = float(world.frame.convergence_deg(self.x, self.y))
            self.heading = math.degrees(math.atan2(-self.x, -self.y)) + gamma

    def state_at(self, t: float) -> PlatformState:
        """True position and attitude at time ``t``."""
        w_yaw, w_pitch, w_roll = self._wobble.at(t)
        att = Attitude((self.heading + w_yaw + 180.0) % 360.0 - 180.0, w_pitch, w_roll)
        return PlatformState(
            t=t,
            lat=self.lat,
            lon=self.lon,
            h=self.home_h + self.cfg.height_m,
            x=self.x,
            y=self.y,
            attitude=att,
            velocity_ned=(0.0, 0.0, 0.0),
            home_h=self.home_h,
        )
