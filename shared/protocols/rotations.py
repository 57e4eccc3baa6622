"""Quaternions and yaw-pitch-roll angles (NED, Z-Y-X order) for moving gimbal angles between frames."""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import NDArray

from shared.contracts.common import AngleFrame, Attitude, GimbalAttitude

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
Quaternion = tuple[float, float, float, float]
"""(w, x, y, z), Hamilton convention; rotates body axes into the reference (earth or platform) frame."""


def wrap_deg(angle: float) -> float:
    """The same angle in (-180, 180]."""
    wrapped = math.fmod(angle, 360.0)
    if wrapped <= -180.0:
        wrapped += 360.0
    elif wrapped > 180.0:
        wrapped -= 360.0
    return wrapped


def quat_from_ypr(yaw_deg: float, pitch_deg: float, roll_deg: float) -> Quaternion:
    """Quaternion of an intrinsic Z (yaw), Y (pitch), X (roll) rotation."""
    hy, hp, hr = (math.radians(a) / 2.0 for a in (yaw_deg, pitch_deg, roll_deg))
    cy, sy = math.cos(hy), math.sin(hy)
    cp, sp = math.cos(hp), math.sin(hp)
    cr, sr = math.cos(hr), math.sin(hr)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def normalized(q: Quaternion) -> Quaternion:
    """The unit quaternion along ``q``; raises ValueError for a zero or non-finite one."""
    norm = math.sqrt(sum(c * c for c in q))
    if not math.isfinite(norm) or norm < 1e-9:
        raise ValueError(f"not a rotation quaternion: {q}")
    w, x, y, z = (c / norm for c in q)
    return (w, x, y, z)


def ypr_from_quat(q: Quaternion) -> tuple[float, float, float]:
    """(yaw, pitch, roll) in degrees of a quaternion; yaw and roll in (-180, 180], pitch in [-90, 90]."""
    w, x, y, z = normalized(q)
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return wrap_deg(math.degrees(yaw)), math.degrees(pitch), wrap_deg(math.degrees(roll))


def ypr_from_quat_arrays(
    w: FloatArray, x: FloatArray, y: FloatArray, z: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`ypr_from_quat` over arrays of quaternions (normalized first); NaN where a quaternion is zero."""
    norm = np.sqrt(w * w + x * x + y * y + z * z)
    with np.errstate(invalid="ignore", divide="ignore"):
        w, x, y, z = (np.where(norm > 1e-9, c / norm, np.nan) for c in (w, x, y, z))
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.degrees(yaw), np.degrees(pitch), np.degrees(roll)


def quat_multiply(a: Quaternion, b: Quaternion) -> Quaternion:
    """Hamilton product ``a * b`` (apply ``b`` in the frame rotated by ``a``)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_conjugate(q: Quaternion) -> Quaternion:
    """The inverse rotation of a unit quaternion."""
    w, x, y, z = q
    return (w, -x, -y, -z)


def _platform_quat(platform: Attitude) -> Quaternion:
    return quat_from_ypr(platform.yaw_deg, platform.pitch_deg, platform.roll_deg)


def gimbal_in_earth(platform: Attitude, gimbal: GimbalAttitude) -> GimbalAttitude:
    """Gimbal angles relative to true north and local level, whatever frame they came in."""
    if gimbal.frame is AngleFrame.EARTH:
        return gimbal
    relative = quat_from_ypr(gimbal.yaw_deg, gimbal.pitch_deg, gimbal.roll_deg)
    yaw, pitch, roll = ypr_from_quat(quat_multiply(_platform_quat(platform), relative))
    return GimbalAttitude(yaw_deg=yaw, pitch_deg=pitch, roll_deg=roll, frame=AngleFrame.EARTH)


def gimbal_in_platform(platform: Attitude, gimbal: GimbalAttitude) -> GimbalAttitude:
    """Gimbal angles relative to the platform body, whatever frame they came in."""
    if gimbal.frame is AngleFrame.PLATFORM:
        return gimbal
    absolute = quat_from_ypr(gimbal.yaw_deg, gimbal.pitch_deg, gimbal.roll_deg)
    yaw, pitch, roll = ypr_from_quat(quat_multiply(quat_conjugate(_platform_quat(platform)), absolute))
    return GimbalAttitude(yaw_deg=yaw, pitch_deg=pitch, roll_deg=roll, frame=AngleFrame.PLATFORM)


def level_pitch(yaw_deg: float, pitch_deg: float, roll_deg: float) -> tuple[float, float, float]:
    """The same orientation with pitch folded into [-90, 90] (yaw and roll turned half a turn if needed)."""
    pitch = wrap_deg(pitch_deg)
    if pitch > 90.0:
        return wrap_deg(yaw_deg + 180.0), 180.0 - pitch, wrap_deg(roll_deg + 180.0)
    if pitch < -90.0:
        return wrap_deg(yaw_deg + 180.0), -180.0 - pitch, wrap_deg(roll_deg + 180.0)
    return wrap_deg(yaw_deg), pitch, wrap_deg(roll_deg)
