"""Pinhole camera with Brown-Conrady distortion (OpenCV convention), and its calibration file."""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

UNDISTORT_TOLERANCE = 1e-13
"""Largest residual |distort(x) - x_d| (normalized units) accepted by :func:`undistort_normalized`."""
UNDISTORT_MAX_ITERATIONS = 40


@dataclass(frozen=True)
class Distortion:
    """Brown-Conrady coefficients as OpenCV orders them: radial k1, k2, k3 and decentering p1, p2.

    x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
    y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y
    with (x, y) the ideal normalized image coordinates (X/Z, Y/Z) and r^2 = x^2 + y^2.
    """

    k1: float = 0.0
    k2: float = 0.0
    k3: float = 0.0
    p1: float = 0.0
    p2: float = 0.0

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.k1, self.k2, self.k3, self.p1, self.p2)):
            raise ValueError("distortion coefficients must be finite")

    @property
    def is_zero(self) -> bool:
        """True when the model is a pure pinhole."""
        return self.k1 == self.k2 == self.k3 == self.p1 == self.p2 == 0.0

    def as_opencv(self) -> FloatArray:
        """Coefficients in OpenCV's order (k1, k2, p1, p2, k3)."""
        return np.array([self.k1, self.k2, self.p1, self.p2, self.k3], dtype=np.float64)

    @classmethod
    def from_opencv(cls, coeffs: ArrayLike) -> Distortion:
        """Build from OpenCV's (k1, k2, p1, p2[, k3[, ...]]); higher-order terms must be zero."""
        c = np.asarray(coeffs, dtype=np.float64).ravel()
        if c.size < 4:
            raise ValueError("OpenCV distortion needs at least k1, k2, p1, p2")
        if c.size > 5 and np.any(c[5:] != 0.0):
            raise ValueError("only the 5-coefficient Brown-Conrady model is supported (k4.. must be 0)")
        k3 = float(c[4]) if c.size >= 5 else 0.0
        return cls(k1=float(c[0]), k2=float(c[1]), k3=k3, p1=float(c[2]), p2=float(c[3]))

    @property
    def max_radius(self) -> float:
        """Largest ideal radius r where the radial mapping r -> r(1 + k1 r^2 + ...) still increases.

        Beyond it the polynomial folds back and two directions would share a pixel, so projection refuses
        points there. Infinite when the mapping is monotonic everywhere.
        """
        # d/dr [r (1 + k1 u + k2 u^2 + k3 u^3)] = 1 + 3 k1 u + 5 k2 u^2 + 7 k3 u^3 with u = r^2.
        coeffs = [7.0 * self.k3, 5.0 * self.k2, 3.0 * self.k1, 1.0]
        while coeffs and coeffs[0] == 0.0:
            coeffs.pop(0)
        if len(coeffs) <= 1:
            return math.inf
        roots = np.roots(coeffs)
        real = roots[np.abs(roots.imag) < 1e-12].real
        positive = real[real > 0.0]
        return float(math.sqrt(positive.min())) if positive.size else math.inf


def _as_points(a: ArrayLike, dim: int) -> FloatArray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise ValueError(f"expected an (N, {dim}) array, got shape {arr.shape}")
    return arr


def distort_normalized(xy: ArrayLike, distortion: Distortion) -> FloatArray:
    """Apply Brown-Conrady distortion to ideal normalized coordinates (N, 2)."""
    p = _as_points(xy, 2)
    d = distortion
    x, y = p[:, 0], p[:, 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3))
    xy2 = 2.0 * x * y
    out = np.empty_like(p)
    out[:, 0] = x * radial + d.p1 * xy2 + d.p2 * (r2 + 2.0 * x * x)
    out[:, 1] = y * radial + d.p1 * (r2 + 2.0 * y * y) + d.p2 * xy2
    return out


def undistort_normalized(xy: ArrayLike, distortion: Distortion) -> FloatArray:
    """Invert :func:`distort_normalized` by Newton's method (vectorized).

    Returns ideal normalized coordinates whose re-distortion matches the input within
    ``UNDISTORT_TOLERANCE``; points with no inverse inside the monotonic domain come back as NaN.
    """
    target = _as_points(xy, 2)
    d = distortion
    if d.is_zero:
        return target.copy()
    out = target.copy()
    active = np.all(np.isfinite(target), axis=1)
    out[~active] = np.nan
    idx = np.flatnonzero(active)
    tx, ty = target[idx, 0], target[idx, 1]
    # Start from one fixed-point step x = x_d / radial(x_d); Newton then needs ~3 steps for 1e-13.
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        r2 = tx * tx + ty * ty
        radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3))
        x = tx / radial
        y = ty / radial
        converged = np.zeros(idx.size, dtype=bool)
        for i in range(UNDISTORT_MAX_ITERATIONS):
            r2 = x * x + y * y
            radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3))
            xy_prod = x * y
            fx = x * radial + 2.0 * d.p1 * xy_prod + d.p2 * (r2 + 2.0 * x * x) - tx
            fy = y * radial + d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * xy_prod - ty
            converged = np.maximum(np.abs(fx), np.abs(fy)) < UNDISTORT_TOLERANCE
            if converged.all() or i == UNDISTORT_MAX_ITERATIONS - 1:
                break
            dradial = d.k1 + r2 * (2.0 * d.k2 + 3.0 * d.k3 * r2)
            j11 = radial + 2.0 * x * x * dradial + 2.0 * d.p1 * y + 6.0 * d.p2 * x
            j12 = 2.0 * xy_prod * dradial + 2.0 * d.p1 * x + 2.0 * d.p2 * y
            j22 = radial + 2.0 * y * y * dradial + 6.0 * d.p1 * y + 2.0 * d.p2 * x
            inv_det = 1.0 / (j11 * j22 - j12 * j12)
            x = x - (j22 * fx - j12 * fy) * inv_det
            y = y - (j11 * fy - j12 * fx) * inv_det
    r_max = d.max_radius
    with np.errstate(invalid="ignore", over="ignore"):
        ok = converged & np.isfinite(x) & np.isfinite(y) & (x * x + y * y < r_max * r_max)
    x[~ok] = np.nan
    y[~ok] = np.nan
    out[idx, 0] = x
    out[idx, 1] = y
    return out


@dataclass(frozen=True)
class Intrinsics:
    """Interior orientation: image size (px), focal lengths and principal point (px), distortion.

    Pixel coordinates follow OpenCV: (u, v) = (column, row), integer values at pixel centres, so the
    image spans [-0.5, width - 0.5] x [-0.5, height - 0.5]. No skew.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: Distortion = field(default_factory=Distortion)

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise ValueError("image size must be positive")
        if not (math.isfinite(self.fx) and math.isfinite(self.fy) and self.fx > 0 and self.fy > 0):
            raise ValueError("focal lengths must be positive and finite")
        if not (math.isfinite(self.cx) and math.isfinite(self.cy)):
            raise ValueError("principal point must be finite")

    @classmethod
    def from_hfov(cls, width: int, height: int, hfov_deg: float, distortion: Distortion | None = None) -> Intrinsics:
        """Square pixels, principal point at the image centre, pinhole horizontal FOV ``hfov_deg``."""
        if not 0.0 < hfov_deg < 180.0:
            raise ValueError("hfov_deg must be in (0, 180)")
        f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(
            width=width,
            height=height,
            fx=f,
            fy=f,
            cx=(width - 1) / 2.0,
            cy=(height - 1) / 2.0,
            distortion=distortion if distortion is not None else Distortion(),
        )

    def zoomed(self, factor: float) -> Intrinsics:
        """Optical zoom by ``factor`` (> 1 narrows the FOV): focal lengths scale, the rest is kept.

        Real zoom lenses also change distortion and principal point; calibrate per zoom step if that matters.
        """
        if not (math.isfinite(factor) and factor > 0):
            raise ValueError("zoom factor must be positive")
        return replace(self, fx=self.fx * factor, fy=self.fy * factor)

    @property
    def hfov_deg(self) -> float:
        """Pinhole horizontal field of view from the left edge of column 0 to the right edge of the last."""
        left = math.atan((self.cx + 0.5) / self.fx)
        right = math.atan((self.width - 0.5 - self.cx) / self.fx)
        return math.degrees(left + right)

    @property
    def vfov_deg(self) -> float:
        """Pinhole vertical field of view, edge to edge."""
        top = math.atan((self.cy + 0.5) / self.fy)
        bottom = math.atan((self.height - 0.5 - self.cy) / self.fy)
        return math.degrees(top + bottom)

    @property
    def camera_matrix(self) -> FloatArray:
        """OpenCV 3x3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def to_opencv(self) -> tuple[FloatArray, FloatArray]:
        """(K, dist_coeffs) for OpenCV functions."""
        return self.camera_matrix, self.distortion.as_opencv()

    @classmethod
    def from_opencv(cls, camera_matrix: ArrayLike, dist_coeffs: ArrayLike, width: int, height: int) -> Intrinsics:
        """Build from OpenCV's K and distortion vector; K must have no skew."""
        K = np.asarray(camera_matrix, dtype=np.float64)
        if K.shape != (3, 3) or K[0, 1] != 0.0 or K[1, 0] != 0.0 or K[2, 0] != 0.0 or K[2, 1] != 0.0:
            raise ValueError("camera matrix must be 3x3 without skew")
        return cls(
            width=int(width),
            height=int(height),
            fx=float(K[0, 0] / K[2, 2]),
            fy=float(K[1, 1] / K[2, 2]),
            cx=float(K[0, 2] / K[2, 2]),
            cy=float(K[1, 2] / K[2, 2]),
            distortion=Distortion.from_opencv(dist_coeffs),
        )

    def distort_normalized(self, xy: ArrayLike) -> FloatArray:
        """Ideal normalized (N, 2) -> distorted normalized (N, 2)."""
        return distort_normalized(xy, self.distortion)

    def undistort_normalized(self, xy: ArrayLike) -> FloatArray:
        """Distorted normalized (N, 2) -> ideal normalized (N, 2); NaN where no inverse exists."""
        return undistort_normalized(xy, self.distortion)

    def project_camera(self, points_cam: ArrayLike) -> FloatArray:
        """Camera-frame points (N, 3), OpenCV axes, to distorted pixels (N, 2).

        Points not in front of the camera (Z <= 0), or outside the distortion model's monotonic domain,
        give NaN: they have no pixel.
        """
        p = _as_points(points_cam, 3)
        z = p[:, 2]
        front = z > 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = p[:, :2] / z[:, None]
        r_max = self.distortion.max_radius
        ok = front & (np.einsum("ij,ij->i", xy, xy) < r_max * r_max)
        xy[~ok] = np.nan
        xy = distort_normalized(xy, self.distortion)
        uv = np.empty_like(xy)
        uv[:, 0] = self.fx * xy[:, 0] + self.cx
        uv[:, 1] = self.fy * xy[:, 1] + self.cy
        return uv

    def pixels_to_normalized(self, pixels: ArrayLike) -> FloatArray:
        """Distorted pixels (N, 2) to ideal normalized coordinates (N, 2); NaN where no inverse exists."""
        uv = _as_points(pixels, 2)
        xy = np.empty_like(uv)
        xy[:, 0] = (uv[:, 0] - self.cx) / self.fx
        xy[:, 1] = (uv[:, 1] - self.cy) / self.fy
        return undistort_normalized(xy, self.distortion)

    def pixels_to_rays(self, pixels: ArrayLike) -> FloatArray:
        """Distorted pixels (N, 2) to unit rays (N, 3) in the camera frame (OpenCV axes); NaN if none."""
        xy = self.pixels_to_normalized(pixels)
        rays = np.empty((xy.shape[0], 3), dtype=np.float64)
        rays[:, :2] = xy
        rays[:, 2] = 1.0
        rays /= np.linalg.norm(rays, axis=1)[:, None]
        return rays

    def in_image(self, pixels: ArrayLike) -> NDArray[np.bool_]:
        """Mask of pixels that fall on the sensor."""
        uv = _as_points(pixels, 2)
        with np.errstate(invalid="ignore"):
            return (
                (uv[:, 0] >= -0.5)
                & (uv[:, 0] <= self.width - 0.5)
                & (uv[:, 1] >= -0.5)
                & (uv[:, 1] <= self.height - 0.5)
            )


class CalibrationFile(BaseModel):
    """The validated on-disk calibration file (JSON): interior orientation of one camera."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)

    format: Literal["inus-camera-calibration"] = Field("inus-camera-calibration", title="File format identifier")
    version: Literal[1] = Field(1, title="File format version")
    model: Literal["brown_conrady_opencv"] = Field("brown_conrady_opencv", title="Distortion model")
    camera: str | None = Field(None, title="Camera identifier", max_length=128)
    width: int = Field(title="Image width (px)", gt=0)
    height: int = Field(title="Image height (px)", gt=0)
    fx: float = Field(title="Focal length along u (px)", gt=0)
    fy: float = Field(title="Focal length along v (px)", gt=0)
    cx: float = Field(title="Principal point u (px)")
    cy: float = Field(title="Principal point v (px)")
    k1: float = Field(0.0, title="Radial coefficient k1")
    k2: float = Field(0.0, title="Radial coefficient k2")
    k3: float = Field(0.0, title="Radial coefficient k3")
    p1: float = Field(0.0, title="Decentering coefficient p1")
    p2: float = Field(0.0, title="Decentering coefficient p2")
    rms_reprojection_px: float | None = Field(None, title="RMS reprojection error of the calibration (px)", ge=0)
    images_used: int | None = Field(None, title="Number of calibration images used", ge=0)

    @model_validator(mode="after")
    def _principal_point_on_sensor(self) -> CalibrationFile:
        if not (-0.5 <= self.cx <= self.width - 0.5 and -0.5 <= self.cy <= self.height - 0.5):
            raise ValueError("principal point must lie on the image")
        return self

    def intrinsics(self) -> Intrinsics:
        """The camera model this file describes."""
        return Intrinsics(
            width=self.width,
            height=self.height,
            fx=self.fx,
            fy=self.fy,
            cx=self.cx,
            cy=self.cy,
            distortion=Distortion(k1=self.k1, k2=self.k2, k3=self.k3, p1=self.p1, p2=self.p2),
        )

    @classmethod
    def from_intrinsics(
        cls,
        intrinsics: Intrinsics,
        camera: str | None = None,
        rms_reprojection_px: float | None = None,
        images_used: int | None = None,
    ) -> CalibrationFile:
        """File content for ``intrinsics`` with optional calibration metadata."""
        d = intrinsics.distortion
        return cls(
            camera=camera,
            width=intrinsics.width,
            height=intrinsics.height,
            fx=intrinsics.fx,
            fy=intrinsics.fy,
            cx=intrinsics.cx,
            cy=intrinsics.cy,
            k1=d.k1,
            k2=d.k2,
            k3=d.k3,
            p1=d.p1,
            p2=d.p2,
            rms_reprojection_px=rms_reprojection_px,
            images_used=images_used,
        )


def save_calibration(path: Path, calibration: CalibrationFile) -> None:
    """Write a calibration file (JSON, atomically replaced)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(calibration.model_dump_json(indent=2) + "\n", encoding="utf-8")
    tmp.replace(path)
    logger.info("wrote calibration %s", path)


def load_calibration(path: Path) -> CalibrationFile:
    """Read and validate a calibration file; raises pydantic.ValidationError on bad content."""
    return CalibrationFile.model_validate(json.loads(Path(path).read_text(encoding="utf-8")))
