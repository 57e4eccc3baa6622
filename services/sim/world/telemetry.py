"""Telemetry of a simulated camera: the true pose, and the reported one with GNSS/attitude errors, delay, jitter.

Sample k is measured at t_k = k / rate (world time) and stamped t_k + delay + jitter_k, so a consumer that
pairs frames with telemetry by time stamp gets a pose that is ``delay`` seconds stale. Errors are pure
functions of (seed, k): a slowly wandering bias (three sines per axis) plus white noise.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from datetime import datetime, timedelta

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from services.sim.world.platforms import PlatformState
from services.sim.world.rig import CameraRig
from shared.contracts.common import (
    AltitudeReference,
    AngleFrame,
    CameraState,
    GeoPosition,
    GimbalAttitude,
    VelocityNED,
)
from shared.contracts.common import Attitude as AttitudeModel
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.geometry.geodesy import LocalOrigin, ned_to_geodetic
from shared.geometry.rotation import Attitude

logger = logging.getLogger(__name__)


class TelemetryNoise(BaseModel):
    """Imperfections of reported telemetry (all zero: the reported pose is the true one)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    gnss_sigma_m: float = Field(0.0, ge=0.0, le=50.0, title="GNSS white noise, horizontal (m, 1 sigma)")
    gnss_bias_m: float = Field(0.0, ge=0.0, le=50.0, title="GNSS wandering bias amplitude, horizontal (m)")
    vertical_factor: float = Field(1.5, ge=0.0, le=10.0, title="Vertical GNSS error relative to horizontal")
    attitude_sigma_deg: float = Field(0.0, ge=0.0, le=10.0, title="Attitude white noise (deg, 1 sigma)")
    attitude_bias_deg: float = Field(0.0, ge=0.0, le=10.0, title="Attitude wandering bias amplitude (deg)")
    delay_s: float = Field(0.0, ge=0.0, le=5.0, title="Time-stamp lag of every sample (s)")
    jitter_s: float = Field(0.0, ge=0.0, le=1.0, title="Uniform time-stamp jitter half-width (s)")
    rate_hz: float = Field(10.0, gt=0.0, le=200.0, title="Telemetry rate (samples/s)")


@dataclass(frozen=True)
class ReportedPose:
    """What the telemetry says: position (ellipsoidal height), platform and gimbal angles, velocity."""

    lat: float
    lon: float
    h: float
    platform: Attitude
    gimbal: Attitude
    """Relative to the platform body."""
    velocity_ned: tuple[float, float, float]


@dataclass(frozen=True)
class TelemetrySample:
    """One telemetry sample: when it was measured and stamped, the truth, and the report."""

    k: int
    t_true: float
    t_stamp: float
    truth: PlatformState
    true_gimbal: Attitude
    reported: ReportedPose
    zoom: float
    hfov_deg: float
    vfov_deg: float


class _Wander:
    """Slow bias per axis: three seeded sines with periods of 40-400 s."""

    def __init__(self, seed: int, salt: int) -> None:
        rng = np.random.default_rng([seed, salt])
        self.periods = rng.uniform(40.0, 400.0, (3, 3))
        self.phases = rng.uniform(0.0, 2 * np.pi, (3, 3))

    def at(self, t: float) -> np.ndarray:
        return np.sin(2 * np.pi * t / self.periods + self.phases).sum(axis=1) / 1.8


class TelemetryStream:
    """Produces the telemetry samples of one rig (deterministic per seed)."""

    def __init__(self, rig: CameraRig, noise: TelemetryNoise, seed: int) -> None:
        self.rig = rig
        self.noise = noise
        self.seed = seed
        self._pos = _Wander(seed, 51)
        self._att = _Wander(seed, 52)

    def sample(self, k: int) -> TelemetrySample:
        """Sample ``k`` (measured at world time k / rate)."""
        nz = self.noise
        t = k / nz.rate_hz
        v = self.rig.view_at(t)
        st = v.platform
        rng = np.random.default_rng([self.seed, 53, k + 2**40])
        white = rng.standard_normal(7)
        jitter = float(rng.uniform(-nz.jitter_s, nz.jitter_s)) if nz.jitter_s > 0 else 0.0
        dn, de, dd = nz.gnss_bias_m * self._pos.at(t) + nz.gnss_sigma_m * white[:3]
        dd *= nz.vertical_factor
        if dn or de or dd:
            lat, lon, h = ned_to_geodetic([[dn, de, dd]], LocalOrigin(st.lat, st.lon, st.h))
            pos = (float(lat[0]), float(lon[0]), float(h[0]))
        else:
            pos = (st.lat, st.lon, st.h)
        da = nz.attitude_bias_deg * self._att.at(t) + nz.attitude_sigma_deg * white[3:6]
        gimbal_err = nz.attitude_sigma_deg * 0.5 * white[6]
        att = st.attitude
        platform = Attitude(_wrap(att.yaw_deg + da[0]), _clamp(att.pitch_deg + da[1], 90.0), att.roll_deg + da[2])
        g = v.gimbal
        gimbal = Attitude(_wrap(g.yaw_deg), _clamp(g.pitch_deg + gimbal_err, 180.0), g.roll_deg)
        return TelemetrySample(
            k=k,
            t_true=t,
            t_stamp=t + nz.delay_s + jitter,
            truth=st,
            true_gimbal=g,
            reported=ReportedPose(*pos, platform=platform, gimbal=gimbal, velocity_ned=st.velocity_ned),
            zoom=v.zoom,
            hfov_deg=v.intrinsics.hfov_deg,
            vfov_deg=v.intrinsics.vfov_deg,
        )


def _wrap(deg: float) -> float:
    return (deg + 180.0) % 360.0 - 180.0


def _clamp(deg: float, limit: float) -> float:
    return max(-limit, min(limit, deg))


def to_contract(sample: TelemetrySample, asset: str, epoch: datetime, *, reported: bool = True) -> Telemetry:
    """The platform's Telemetry message of a sample (reported values, or the truth for reference)."""
    if reported:
        r = sample.reported
        lat, lon, h, att, gim, vel = r.lat, r.lon, r.h, r.platform, r.gimbal, r.velocity_ned
        stamp = sample.t_stamp
    else:
        st = sample.truth
        lat, lon, h, att, gim, vel = st.lat, st.lon, st.h, st.attitude, sample.true_gimbal, st.velocity_ned
        stamp = sample.t_true
    return Telemetry(
        id=f"{asset}-{'tel' if reported else 'truth'}-{sample.k}",
        timestamp=epoch + timedelta(seconds=stamp),
        asset=asset,
        sample_time=epoch + timedelta(seconds=stamp),
        source=TelemetrySource.SIM,
        position=GeoPosition(lat=lat, lon=lon, alt_m=h, alt_ref=AltitudeReference.ELLIPSOID),
        platform=AttitudeModel(yaw_deg=att.yaw_deg, pitch_deg=att.pitch_deg, roll_deg=att.roll_deg),
        gimbal=GimbalAttitude(
            yaw_deg=gim.yaw_deg, pitch_deg=gim.pitch_deg, roll_deg=gim.roll_deg, frame=AngleFrame.PLATFORM
        ),
        camera=CameraState(zoom=sample.zoom, hfov_deg=sample.hfov_deg, vfov_deg=sample.vfov_deg),
        velocity=VelocityNED(north=vel[0], east=vel[1], down=vel[2]),
        home_alt_m=sample.truth.home_h,
    )


def as_msl(sample: Telemetry, geoid_undulation_m: float) -> Telemetry:
    """The same sample with altitudes above mean sea level (MAVLink and ST 0601 carry MSL)."""
    pos = sample.position
    home = None if sample.home_alt_m is None else sample.home_alt_m - geoid_undulation_m
    msl = GeoPosition(lat=pos.lat, lon=pos.lon, alt_m=pos.alt_m - geoid_undulation_m, alt_ref=AltitudeReference.MSL)
    return sample.model_copy(update={"position": msl, "home_alt_m": home})
