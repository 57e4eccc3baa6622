"""Rotations: platform attitude, gimbal angles (MAVLink, MISB ST 0601) and the camera-to-NED matrix.

Frames (all right-handed):
- NED: local north, east, down at the platform.
- Platform body (FRD): x forward (nose), y right wing, z down.
- Gimbal (FRD): x along the optical axis, y to the right of the image, z towards the bottom of the image.
- Camera (OpenCV): x right, y down, z forward along the optical axis.

Angles, in degrees, are aerospace Z-Y-X (intrinsic): yaw about z (clockwise from north seen from above),
then pitch about the new y (positive raises the nose / the optical axis), then roll about the new x
(positive lowers the right wing / turns the image clockwise as seen from behind the camera).
The matrix of an attitude maps vectors of the rotated frame into the reference frame: R = Rz(yaw) Ry(pitch) Rx(roll).
Gimbal pitch -90 means the optical axis points straight down.
"""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation, Slerp

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

GimbalFrame = Literal["platform", "heading", "earth"]
"""Reference of gimbal angles.

- ``platform``: relative to the platform body axes (a hard-mounted or body-referenced gimbal; MISB ST 0601
  sensor relative angles).
- ``heading``: yaw relative to the platform heading, pitch and roll relative to the local horizon (MAVLink's
  "vehicle frame": the earth frame rotated about down so that x points along the vehicle's heading).
- ``earth``: relative to local NED (MAVLink's "earth frame": yaw from true north).
"""

R_CAMERA_TO_GIMBAL: FloatArray = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
"""Maps OpenCV camera axes (right, down, forward) to gimbal FRD axes (forward, right, down)."""
R_CAMERA_TO_GIMBAL.setflags(write=False)


@dataclass(frozen=True)
class Attitude:
    """Z-Y-X Euler angles in degrees (yaw/heading, pitch, roll); see the module docstring."""

    yaw_deg: float
    pitch_deg: float
    roll_deg: float

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.yaw_deg, self.pitch_deg, self.roll_deg)):
            raise ValueError("attitude angles must be finite")

    def matrix(self) -> FloatArray:
        """R = Rz(yaw) Ry(pitch) Rx(roll): rotated-frame vectors into the reference frame."""
        return euler_zyx_to_matrix(self.yaw_deg, self.pitch_deg, self.roll_deg)

    @classmethod
    def from_matrix(cls, matrix: ArrayLike) -> Attitude:
        """Z-Y-X angles of a rotation matrix (at pitch +-90 yaw and roll are not unique; roll is set to 0)."""
        yaw, pitch, roll = matrix_to_euler_zyx(matrix)
        return cls(yaw, pitch, roll)


def rotate(matrix: ArrayLike, vectors: ArrayLike) -> FloatArray:
    """Apply a 3x3 matrix to row vectors (N, 3): returns (matrix @ v) for each row."""
    return np.einsum("ij,nj->ni", np.asarray(matrix, dtype=np.float64), np.asarray(vectors, dtype=np.float64))


def euler_zyx_to_matrix(yaw_deg: float, pitch_deg: float, roll_deg: float) -> FloatArray:
    """Rz(yaw) Ry(pitch) Rx(roll)."""
    return Rotation.from_euler("ZYX", [yaw_deg, pitch_deg, roll_deg], degrees=True).as_matrix()


def matrix_to_euler_zyx(matrix: ArrayLike) -> tuple[float, float, float]:
    """(yaw, pitch, roll) in degrees of a rotation matrix, yaw in [-180, 180)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock at pitch +-90: roll is set to 0
        yaw, pitch, roll = Rotation.from_matrix(np.asarray(matrix, dtype=np.float64)).as_euler("ZYX", degrees=True)
    return float(yaw), float(pitch), float(roll)


def heading_matrix(yaw_deg: float) -> FloatArray:
    """Rotation about local down by ``yaw_deg`` (the heading-aligned horizontal frame into NED)."""
    return euler_zyx_to_matrix(yaw_deg, 0.0, 0.0)


def camera_to_ned(platform_att: Attitude, gimbal_att: Attitude, gimbal_frame: GimbalFrame) -> FloatArray:
    """3x3 matrix mapping camera-frame vectors (OpenCV axes) into local NED.

    ``platform_att`` is the body attitude relative to NED; ``gimbal_att`` the gimbal (optical axis) attitude
    relative to ``gimbal_frame``. With ``earth`` the platform attitude does not enter; with ``heading``
    only its yaw does.
    """
    g = gimbal_att.matrix()
    if gimbal_frame == "platform":
        ref = platform_att.matrix()
    elif gimbal_frame == "heading":
        ref = heading_matrix(platform_att.yaw_deg)
    elif gimbal_frame == "earth":
        ref = np.eye(3)
    else:
        raise ValueError(f"unknown gimbal frame {gimbal_frame!r}")
    return ref @ g @ R_CAMERA_TO_GIMBAL


def gimbal_attitude(platform_att: Attitude, r_cam_to_ned: ArrayLike, gimbal_frame: GimbalFrame) -> Attitude:
    """Inverse of :func:`camera_to_ned`: the gimbal angles that give ``r_cam_to_ned`` in ``gimbal_frame``."""
    r = np.asarray(r_cam_to_ned, dtype=np.float64) @ R_CAMERA_TO_GIMBAL.T
    if gimbal_frame == "platform":
        r = platform_att.matrix().T @ r
    elif gimbal_frame == "heading":
        r = heading_matrix(platform_att.yaw_deg).T @ r
    elif gimbal_frame != "earth":
        raise ValueError(f"unknown gimbal frame {gimbal_frame!r}")
    return Attitude.from_matrix(r)


def optical_axis_ned(r_cam_to_ned: ArrayLike) -> FloatArray:
    """Unit vector of the optical axis (camera +z) in NED."""
    return np.asarray(r_cam_to_ned, dtype=np.float64)[:, 2].copy()


def quat_wxyz_to_matrix(q_wxyz: ArrayLike) -> FloatArray:
    """Hamilton quaternion (w, x, y, z), as MAVLink sends it, to a rotation matrix (normalized first)."""
    q = np.asarray(q_wxyz, dtype=np.float64).ravel()
    if q.size != 4 or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
        raise ValueError("quaternion must be 4 finite numbers with non-zero norm")
    return Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()


def matrix_to_quat_wxyz(matrix: ArrayLike) -> FloatArray:
    """Rotation matrix to a unit quaternion (w, x, y, z) with w >= 0."""
    x, y, z, w = Rotation.from_matrix(np.asarray(matrix, dtype=np.float64)).as_quat()
    q = np.array([w, x, y, z])
    return -q if w < 0 else q


def camera_to_ned_mavlink(platform_yaw_deg: float, q_wxyz: ArrayLike, yaw_in_earth_frame: bool) -> FloatArray:
    """Camera-to-NED from MAVLink GIMBAL_DEVICE_ATTITUDE_STATUS.

    ``q_wxyz`` rotates gimbal FRD vectors into the earth frame (flag GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME)
    or into the vehicle frame, the earth frame turned by the vehicle yaw (GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME):
    q_earth = q_yaw(vehicle) * q_vehicle. ``platform_yaw_deg`` is only used in the vehicle frame.
    """
    g = quat_wxyz_to_matrix(q_wxyz)
    ref = np.eye(3) if yaw_in_earth_frame else heading_matrix(platform_yaw_deg)
    return ref @ g @ R_CAMERA_TO_GIMBAL


def mavlink_quaternion(platform_yaw_deg: float, r_cam_to_ned: ArrayLike, yaw_in_earth_frame: bool) -> FloatArray:
    """Inverse of :func:`camera_to_ned_mavlink`: the quaternion (w, x, y, z) a gimbal would report."""
    g = np.asarray(r_cam_to_ned, dtype=np.float64) @ R_CAMERA_TO_GIMBAL.T
    if not yaw_in_earth_frame:
        g = heading_matrix(platform_yaw_deg).T @ g
    return matrix_to_quat_wxyz(g)


@dataclass(frozen=True)
class MisbAngles:
    """MISB ST 0601 angles, degrees.

    Platform heading (tag 5, from true north, clockwise), pitch (tag 6 / 90, nose up positive), roll
    (tag 7 / 91, right wing down positive); sensor relative azimuth (tag 18, clockwise from the platform
    nose seen from above), elevation (tag 19, negative below the platform's longitudinal-transverse plane)
    and roll (tag 20, clockwise seen from behind the camera), applied in that order about the platform axes.
    """

    platform_heading_deg: float
    platform_pitch_deg: float
    platform_roll_deg: float
    sensor_azimuth_deg: float
    sensor_elevation_deg: float
    sensor_roll_deg: float

    def platform(self) -> Attitude:
        """Platform attitude relative to NED."""
        return Attitude(self.platform_heading_deg, self.platform_pitch_deg, self.platform_roll_deg)

    def sensor(self) -> Attitude:
        """Sensor attitude relative to the platform body."""
        return Attitude(self.sensor_azimuth_deg, self.sensor_elevation_deg, self.sensor_roll_deg)

    def camera_to_ned(self) -> FloatArray:
        """3x3 camera (OpenCV axes) to NED."""
        return camera_to_ned(self.platform(), self.sensor(), "platform")

    @classmethod
    def from_camera_to_ned(cls, platform_att: Attitude, r_cam_to_ned: ArrayLike) -> MisbAngles:
        """The ST 0601 angles a sensor would report for this platform attitude and camera rotation."""
        s = gimbal_attitude(platform_att, r_cam_to_ned, "platform")
        return cls(
            platform_att.yaw_deg % 360.0,
            platform_att.pitch_deg,
            platform_att.roll_deg,
            s.yaw_deg % 360.0,
            s.pitch_deg,
            s.roll_deg % 360.0,
        )


def lever_arm_ned(platform_att: Attitude, lever_arm_frd_m: ArrayLike) -> FloatArray:
    """NED offset (m) of the camera's projection centre from the position reference (GNSS antenna).

    ``lever_arm_frd_m`` is that offset in platform body axes (forward, right, down).
    """
    arm = np.asarray(lever_arm_frd_m, dtype=np.float64).reshape(3)
    return platform_att.matrix() @ arm


def small_rotation(rotvec_rad: ArrayLike) -> FloatArray:
    """Rotation matrix of a rotation vector (axis * angle, radians)."""
    return Rotation.from_rotvec(np.asarray(rotvec_rad, dtype=np.float64)).as_matrix()


def interpolate_rotations(times: ArrayLike, matrices: ArrayLike, t_query: ArrayLike) -> FloatArray:
    """Spherical-linear interpolation of rotation matrices (M, 3, 3) sampled at ``times`` to ``t_query``.

    Queries outside [times[0], times[-1]] raise ValueError: attitude is never extrapolated.
    """
    t = np.asarray(times, dtype=np.float64)
    q = np.atleast_1d(np.asarray(t_query, dtype=np.float64))
    if q.min() < t[0] or q.max() > t[-1]:
        raise ValueError("interpolation time outside the attitude samples")
    slerp = Slerp(t, Rotation.from_matrix(np.asarray(matrices, dtype=np.float64)))
    return slerp(q).as_matrix()
