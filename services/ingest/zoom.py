"""Digital zoom: scale the image about the principal point, and the field of view the zoomed frame has.

Scaling by ``z`` about the principal point (cx, cy) maps pixel u to z (u - cx) + cx. The zoomed image is then
exactly the camera ``Intrinsics.zoomed(z)``: focal lengths times z, same principal point, same distortion
coefficients (they act on normalized coordinates, which the scaling keeps). So localization stays exact if it
uses the frame's ``pose.camera`` (zoom and field of view) or the calibration zoomed by ``pose.camera.zoom``.
"""

from __future__ import annotations

import logging
import math

import cv2
import numpy as np

from shared.contracts.common import CameraState
from shared.geometry.camera import Intrinsics

logger = logging.getLogger(__name__)

MAX_ZOOM = 200.0


def principal_point(intrinsics: Intrinsics | None, width: int, height: int) -> tuple[float, float]:
    """The principal point of the camera (px), the image centre when it is not calibrated."""
    if intrinsics is not None:
        return intrinsics.cx, intrinsics.cy
    return (width - 1) / 2.0, (height - 1) / 2.0


def apply_digital_zoom(image: np.ndarray, factor: float, cx: float, cy: float) -> np.ndarray:
    """The image scaled by ``factor`` (>= 1) about (cx, cy), same size; unchanged at factor 1."""
    if factor <= 1.0:
        return image
    height, width = image.shape[:2]
    m = np.array([[factor, 0.0, cx * (1.0 - factor)], [0.0, factor, cy * (1.0 - factor)]], dtype=np.float64)
    return cv2.warpAffine(image, m, (width, height), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def _narrowed(fov_deg: float | None, factor: float) -> float | None:
    if fov_deg is None:
        return None
    return math.degrees(2.0 * math.atan(math.tan(math.radians(fov_deg) / 2.0) / factor))


def effective_camera(reported: CameraState | None, intrinsics: Intrinsics | None, digital: float) -> CameraState | None:
    """Zoom and field of view of the published frame.

    The reported state (telemetry: optical zoom and its FOV) wins over the calibration's zoom-1 FOV; the
    digital factor multiplies the zoom and narrows the FOV as a pinhole about the principal point does.
    """
    optical = reported.zoom if reported is not None and reported.zoom is not None else 1.0
    hfov = reported.hfov_deg if reported is not None else None
    vfov = reported.vfov_deg if reported is not None else None
    if hfov is None and intrinsics is not None:
        zoomed = intrinsics.zoomed(optical * digital)
        hfov, vfov = zoomed.hfov_deg, zoomed.vfov_deg
    else:
        hfov, vfov = _narrowed(hfov, digital), _narrowed(vfov, digital)
    if reported is None and intrinsics is None and digital == 1.0:
        return None
    return CameraState(zoom=min(optical * digital, MAX_ZOOM), hfov_deg=hfov, vfov_deg=vfov)
