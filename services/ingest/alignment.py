"""Time alignment: a pose buffer per asset, and the pose at a frame's capture time.

Positions are interpolated linearly (longitude across the antimeridian), platform and gimbal attitudes by
spherical-linear interpolation of their rotation quaternions (the Z-Y-X convention of
``shared.protocols.rotations``; it agrees with ``shared.geometry.rotation.interpolate_rotations``, which costs
about 0.5 ms a call to set up, too much at 30 frames a second), so a yaw going from 359 to 1 degree passes
through 0, not 180. Beyond the newest sample the position is carried
on by the reported velocity for a short while (extrapolated), the attitude held; further off, or across a
gap in the telemetry, the nearest pose is attached and flagged stale; older still, the pose is missing.
"""

from __future__ import annotations

import bisect
import logging
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime

from shared.contracts.common import AngleFrame, Attitude, CameraState, GeoPosition, GimbalAttitude, Pose, VelocityNED
from shared.contracts.frames import PoseQuality
from shared.contracts.telemetry import Telemetry
from shared.geometry.geodesy import LocalOrigin, ned_to_geodetic
from shared.protocols.rotations import Quaternion, gimbal_in_earth, normalized, quat_from_ypr, wrap_deg, ypr_from_quat

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class AlignedPose:
    """The pose attached to a frame, how it was obtained, and how far the nearest sample is (s)."""

    pose: Pose | None
    quality: PoseQuality
    age_s: float | None


def _lerp(a: float, b: float, f: float) -> float:
    return a + (b - a) * f


def _lerp_opt(a: float | None, b: float | None, f: float) -> float | None:
    if a is None or b is None:
        return a if f < 0.5 else b
    return _lerp(a, b, f)


def slerp(a: Quaternion, b: Quaternion, f: float) -> Quaternion:
    """Spherical-linear interpolation of unit quaternions, along the shorter arc (``f`` clamped to [0, 1])."""
    f = min(max(f, 0.0), 1.0)
    dot = sum(x * y for x, y in zip(a, b, strict=True))
    if dot < 0.0:  # q and -q are the same rotation: take the short way
        b = (-b[0], -b[1], -b[2], -b[3])
        dot = -dot
    if dot > 0.9995:  # nearly equal: a normalized linear blend is exact enough and stable
        w, x, y, z = (p + (q - p) * f for p, q in zip(a, b, strict=True))
        return normalized((w, x, y, z))
    theta = math.acos(dot)
    sin_theta = math.sin(theta)
    ka, kb = math.sin((1.0 - f) * theta) / sin_theta, math.sin(f * theta) / sin_theta
    w, x, y, z = (ka * p + kb * q for p, q in zip(a, b, strict=True))
    return (w, x, y, z)


def _slerp_angles(a: tuple[float, float, float], b: tuple[float, float, float], f: float) -> tuple[float, float, float]:
    """Z-Y-X angles (deg) between two attitudes, by slerp of their rotations."""
    return ypr_from_quat(slerp(quat_from_ypr(*a), quat_from_ypr(*b), f))


def _position(a: GeoPosition, b: GeoPosition, f: float) -> GeoPosition:
    if a.alt_ref is not b.alt_ref:
        return a if f < 0.5 else b
    dlon = wrap_deg(b.lon - a.lon)
    lon = wrap_deg(a.lon + dlon * f)
    return GeoPosition(lat=_lerp(a.lat, b.lat, f), lon=lon, alt_m=_lerp(a.alt_m, b.alt_m, f), alt_ref=a.alt_ref)


def _platform(a: Attitude | None, b: Attitude | None, f: float) -> Attitude | None:
    if a is None or b is None:
        return a if f < 0.5 else b
    yaw, pitch, roll = _slerp_angles((a.yaw_deg, a.pitch_deg, a.roll_deg), (b.yaw_deg, b.pitch_deg, b.roll_deg), f)
    return Attitude(yaw_deg=yaw % 360.0, pitch_deg=max(-90.0, min(90.0, pitch)), roll_deg=roll)


def _gimbal(sa: Telemetry, sb: Telemetry, f: float) -> GimbalAttitude | None:
    a, b = sa.gimbal, sb.gimbal
    if a is None or b is None:
        return a if f < 0.5 else b
    if a.frame is not b.frame:
        if sa.platform is None or sb.platform is None:
            return a if f < 0.5 else b
        a, b = gimbal_in_earth(sa.platform, a), gimbal_in_earth(sb.platform, b)
    yaw, pitch, roll = _slerp_angles((a.yaw_deg, a.pitch_deg, a.roll_deg), (b.yaw_deg, b.pitch_deg, b.roll_deg), f)
    yaw = yaw % 360.0 if a.frame is AngleFrame.EARTH else wrap_deg(yaw)
    return GimbalAttitude(yaw_deg=yaw, pitch_deg=pitch, roll_deg=roll, frame=a.frame)


def _camera(a: CameraState | None, b: CameraState | None, f: float) -> CameraState | None:
    if a is None or b is None:
        return a if f < 0.5 else b
    return CameraState(
        zoom=_lerp_opt(a.zoom, b.zoom, f),
        hfov_deg=_lerp_opt(a.hfov_deg, b.hfov_deg, f),
        vfov_deg=_lerp_opt(a.vfov_deg, b.vfov_deg, f),
    )


def _velocity(a: VelocityNED | None, b: VelocityNED | None, f: float) -> VelocityNED | None:
    if a is None or b is None:
        return a if f < 0.5 else b
    return VelocityNED(north=_lerp(a.north, b.north, f), east=_lerp(a.east, b.east, f), down=_lerp(a.down, b.down, f))


def pose_of(sample: Telemetry) -> Pose:
    """The pose a telemetry sample reports."""
    return Pose(
        position=sample.position,
        platform=sample.platform,
        gimbal=sample.gimbal,
        camera=sample.camera,
        velocity=sample.velocity,
    )


def interpolate(a: Telemetry, b: Telemetry, t: datetime) -> Pose:
    """The pose at ``t`` between samples ``a`` and ``b`` (``a`` not later than ``b``)."""
    span = (b.sample_time - a.sample_time).total_seconds()
    f = 0.0 if span <= 0 else (t - a.sample_time).total_seconds() / span
    return Pose(
        position=_position(a.position, b.position, f),
        platform=_platform(a.platform, b.platform, f),
        gimbal=_gimbal(a, b, f),
        camera=_camera(a.camera, b.camera, f),
        velocity=_velocity(a.velocity, b.velocity, f),
    )


def extrapolate(sample: Telemetry, dt_s: float) -> Pose:
    """The sample's pose moved ``dt_s`` seconds on (or back) along its velocity; attitude held."""
    pose = pose_of(sample)
    v = sample.velocity
    if v is None or dt_s == 0:
        return pose
    p = sample.position
    lat, lon, alt = ned_to_geodetic([v.north * dt_s, v.east * dt_s, v.down * dt_s], LocalOrigin(p.lat, p.lon, p.alt_m))
    moved = GeoPosition(lat=float(lat[0]), lon=wrap_deg(float(lon[0])), alt_m=float(alt[0]), alt_ref=p.alt_ref)
    return pose.model_copy(update={"position": moved})


class PoseBuffer:
    """The recent telemetry of one asset, ordered by sample time; thread-safe."""

    def __init__(
        self,
        *,
        max_samples: int = 4096,
        max_gap_s: float = 2.0,
        max_extrapolation_s: float = 0.5,
        max_age_s: float = 10.0,
        fixed: Pose | None = None,
        prepare: Callable[[Telemetry], Telemetry] | None = None,
    ) -> None:
        self.max_samples = max_samples
        self.prepare = prepare
        """Applied to each sample added (the asset's height normalisation), or None."""
        self.max_gap_s = max_gap_s
        self.max_extrapolation_s = max_extrapolation_s
        self.max_age_s = max_age_s
        self.fixed = fixed
        self._times: list[float] = []
        self._samples: list[Telemetry] = []
        self._lock = threading.Lock()
        self._added = threading.Condition(self._lock)

    def add(self, sample: Telemetry) -> None:
        """Insert a sample (out-of-order samples go to their place; same time replaces)."""
        if self.prepare is not None:
            sample = self.prepare(sample)
        t = sample.sample_time.timestamp()
        with self._lock:
            i = bisect.bisect_left(self._times, t)
            if i < len(self._times) and self._times[i] == t:
                self._samples[i] = sample
                return
            self._times.insert(i, t)
            self._samples.insert(i, sample)
            if len(self._times) > self.max_samples:
                del self._times[0]
                del self._samples[0]
            self._added.notify_all()

    def extend(self, samples: list[Telemetry]) -> None:
        """Insert many samples, keeping at least all of them (the buffer grows to hold a whole file)."""
        with self._lock:
            self.max_samples = max(self.max_samples, len(self._samples) + len(samples))
        for sample in samples:
            self.add(sample)

    def __len__(self) -> int:
        return len(self._times)

    def wait_past(self, t: datetime, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` for a sample at or after ``t`` (so ``t`` can be interpolated, not
        extrapolated); returns whether one is there. A fixed pose never waits."""
        if self.fixed is not None:
            return True
        ts = t.timestamp()
        with self._added:
            return self._added.wait_for(lambda: bool(self._times) and self._times[-1] >= ts, timeout_s)

    @property
    def newest(self) -> Telemetry | None:
        """The latest sample by sample time."""
        with self._lock:
            return self._samples[-1] if self._samples else None

    def at(self, t: datetime) -> AlignedPose:
        """The pose at ``t`` with its quality (see the module docstring)."""
        if self.fixed is not None:
            return AlignedPose(self.fixed, PoseQuality.FIXED, None)
        ts = t.timestamp()
        with self._lock:
            if not self._times:
                return AlignedPose(None, PoseQuality.MISSING, None)
            i = bisect.bisect_left(self._times, ts)
            if i < len(self._times) and self._times[i] == ts:
                return AlignedPose(pose_of(self._samples[i]), PoseQuality.INTERPOLATED, 0.0)
            before = self._samples[i - 1] if i > 0 else None
            after = self._samples[i] if i < len(self._samples) else None
            t_before = self._times[i - 1] if i > 0 else -math.inf
            t_after = self._times[i] if i < len(self._times) else math.inf
        age = min(ts - t_before, t_after - ts)
        if age > self.max_age_s:
            return AlignedPose(None, PoseQuality.MISSING, age)
        if before is not None and after is not None:
            if t_after - t_before <= self.max_gap_s:
                return AlignedPose(interpolate(before, after, t), PoseQuality.INTERPOLATED, age)
            nearest = before if ts - t_before <= t_after - ts else after
            return AlignedPose(pose_of(nearest), PoseQuality.STALE, age)
        edge = before if before is not None else after
        assert edge is not None
        if age <= self.max_extrapolation_s:
            dt = ts - (t_before if before is not None else t_after)
            return AlignedPose(extrapolate(edge, dt), PoseQuality.EXTRAPOLATED, age)
        return AlignedPose(pose_of(edge), PoseQuality.STALE, age)
