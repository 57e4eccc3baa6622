"""Camera pose in WGS84 and the rigorous world-to-pixel projection through ECEF."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shared.geometry.camera import Intrinsics
from shared.geometry.geodesy import ecef_to_geodetic, geodetic_to_ecef, ned_to_ecef_matrix
from shared.geometry.rotation import Attitude, GimbalFrame, camera_to_ned, lever_arm_ned

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class CameraPose:
    """Exterior orientation: projection centre (WGS84, ellipsoidal height) and camera-to-NED rotation.

    ``R_cam_to_ned`` maps camera-frame vectors (OpenCV axes) into the local NED frame at (lat, lon).
    """

    lat: float
    lon: float
    h_ellipsoid: float
    R_cam_to_ned: FloatArray

    def __post_init__(self) -> None:
        r = np.asarray(self.R_cam_to_ned, dtype=np.float64)
        if r.shape != (3, 3) or not np.allclose(r @ r.T, np.eye(3), atol=1e-9) or np.linalg.det(r) < 0:
            raise ValueError("R_cam_to_ned must be a 3x3 rotation matrix")
        if not all(math.isfinite(v) for v in (self.lat, self.lon, self.h_ellipsoid)):
            raise ValueError("pose position must be finite")
        if not -90.0 <= self.lat <= 90.0:
            raise ValueError("latitude out of range")
        object.__setattr__(self, "R_cam_to_ned", r)

    @classmethod
    def from_platform(
        cls,
        lat: float,
        lon: float,
        h_ellipsoid: float,
        platform_att: Attitude,
        gimbal_att: Attitude,
        gimbal_frame: GimbalFrame,
        lever_arm_frd_m: ArrayLike | None = None,
    ) -> CameraPose:
        """Pose from the platform position and attitude, gimbal angles and an optional lever arm.

        (lat, lon, h_ellipsoid) is the platform's position reference (GNSS antenna); the lever arm, in body
        FRD metres, moves it to the camera's projection centre along the true ellipsoidal geometry.
        """
        r = camera_to_ned(platform_att, gimbal_att, gimbal_frame)
        if lever_arm_frd_m is None:
            return cls(lat, lon, h_ellipsoid, r)
        offset = ned_to_ecef_matrix(lat, lon) @ lever_arm_ned(platform_att, lever_arm_frd_m)
        clat, clon, ch = ecef_to_geodetic(geodetic_to_ecef(lat, lon, h_ellipsoid) + offset)
        # The camera's NED frame differs from the antenna's by micro-radians; re-express R there exactly.
        r_ecef = ned_to_ecef_matrix(lat, lon) @ r
        r_cam = ned_to_ecef_matrix(float(clat[0]), float(clon[0])).T @ r_ecef
        return cls(float(clat[0]), float(clon[0]), float(ch[0]), r_cam)

    def ecef(self) -> FloatArray:
        """ECEF (3,) of the projection centre."""
        return geodetic_to_ecef(self.lat, self.lon, self.h_ellipsoid)[0]

    def r_cam_to_ecef(self) -> FloatArray:
        """3x3 camera (OpenCV axes) to ECEF."""
        return ned_to_ecef_matrix(self.lat, self.lon) @ self.R_cam_to_ned


def world_to_camera(pose: CameraPose, lat: ArrayLike, lon: ArrayLike, h: ArrayLike) -> FloatArray:
    """WGS84 points (ellipsoidal heights) to camera-frame coordinates (N, 3), metres, OpenCV axes."""
    d = geodetic_to_ecef(lat, lon, h) - pose.ecef()
    return np.einsum("nj,jk->nk", d, pose.r_cam_to_ecef())


def world_to_pixel(
    pose: CameraPose, intrinsics: Intrinsics, lat: ArrayLike, lon: ArrayLike, h: ArrayLike
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Project WGS84 points into distorted pixels.

    Returns (pixels (N, 2), valid (N,)): valid means in front of the camera and inside the distortion
    model's domain; invalid pixels are NaN. Pixels may be valid yet off the sensor (see
    :meth:`Intrinsics.in_image`).
    """
    uv = intrinsics.project_camera(world_to_camera(pose, lat, lon, h))
    return uv, np.all(np.isfinite(uv), axis=1)
