"""Error of each ground fix: first-order propagation of pose, timing, pixel and terrain errors to CE90/LE90.

Each independent error source k with standard deviation sigma_k is applied as +-sigma_k (central divided
difference, a numerical Jacobian scaled by sigma), the two fixes are recomputed through the same ray-to-ground
solver, and the fix covariance is sum_k J_k J_k^T with J_k = (X(+sigma_k) - X(-sigma_k)) / 2, expressed in
local ENU at the fix. CE90 is then the radius of the circle that holds 90% of that horizontal Gaussian,
computed exactly for its two axes (not 2.146 x a mean sigma); LE90 = 1.6449 x the vertical sigma.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq
from scipy.special import ndtr
from scipy.stats import chi2

from shared.geometry.camera import Intrinsics
from shared.geometry.geodesy import enu_to_ecef_matrices, ned_to_ecef_matrix
from shared.geometry.ground import DEFAULT_MAX_RANGE_M, GroundFix, rays_to_ground
from shared.geometry.projection import CameraPose
from shared.geometry.rotation import small_rotation
from shared.geometry.surface import Surface

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

LE90_FACTOR = 1.6448536269514722
"""Two-sided 90% quantile of a 1-D standard normal."""
ELLIPSE90_FACTOR = float(math.sqrt(chi2.ppf(0.9, 2)))
"""Scale from 1-sigma axes to the 2-D ellipse that holds 90% (2.1460)."""


@dataclass(frozen=True)
class ErrorModel:
    """1-sigma errors of one fix's sources; all independent and zero-mean.

    Attitude errors are a small rotation of the camera in local NED: ``sigma_tilt_deg`` about north and
    about east (level errors), ``sigma_heading_deg`` about down. Position sigmas are per axis (the 2-D RMS
    of a ``sigma_horizontal_m`` GNSS is sqrt(2) times that). A timing error ``sigma_time_s`` between the
    frame and its pose moves the camera by ``velocity_ned_mps`` x dt and turns it by
    ``angular_rate_ned_dps`` x dt.
    """

    sigma_horizontal_m: float = 1.0
    sigma_vertical_m: float = 1.5
    sigma_tilt_deg: float = 0.5
    sigma_heading_deg: float = 0.5
    sigma_pixel: float = 1.0
    sigma_time_s: float = 0.0
    sigma_surface_m: float = 0.0
    velocity_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    angular_rate_ned_dps: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        sigmas = (
            self.sigma_horizontal_m,
            self.sigma_vertical_m,
            self.sigma_tilt_deg,
            self.sigma_heading_deg,
            self.sigma_pixel,
            self.sigma_time_s,
            self.sigma_surface_m,
        )
        if not all(math.isfinite(s) and s >= 0.0 for s in sigmas):
            raise ValueError("sigmas must be finite and non-negative")


@dataclass(frozen=True)
class FixUncertainty:
    """Per-fix error estimate. Entries whose perturbed rays miss the ground have infinite CE90/LE90."""

    cov_enu: FloatArray = field(repr=False)
    """(N, 3, 3) covariance (m^2) in local east-north-up at the fix."""
    ce90_m: FloatArray
    le90_m: FloatArray
    ellipse_semi_major_m: FloatArray
    """Semi-major axis of the 90% error ellipse (m)."""
    ellipse_semi_minor_m: FloatArray
    ellipse_azimuth_deg: FloatArray
    """Azimuth of the semi-major axis, degrees clockwise from true north in [0, 180)."""
    defined: NDArray[np.bool_]


@lru_cache(maxsize=1)
def _ce90_table() -> tuple[FloatArray, FloatArray]:
    """CE90 / sigma_major as a function of rho = sigma_minor / sigma_major, tabulated on [0, 1]."""
    nodes, weights = np.polynomial.legendre.leggauss(256)
    t = nodes * (np.pi / 2.0)
    w = weights * (np.pi / 2.0)

    def prob_inside(r: float, rho: float) -> float:
        # P(x^2 + y^2 <= r^2), x ~ N(0, 1), y ~ N(0, rho^2), with x = r sin t.
        x = r * np.sin(t)
        inner = 2.0 * ndtr(r * np.cos(t) / rho) - 1.0
        return float(np.sum(w * np.exp(-0.5 * x * x) / math.sqrt(2.0 * math.pi) * inner * r * np.cos(t)))

    rhos = np.linspace(0.0, 1.0, 401)
    values = np.empty_like(rhos)
    values[0] = LE90_FACTOR
    for i, rho in enumerate(rhos[1:], start=1):
        values[i] = brentq(lambda r, rho=rho: prob_inside(r, rho) - 0.9, 1.0, 3.0, xtol=1e-12)
    return rhos, values


def ce90_from_cov2(cov_en: ArrayLike) -> FloatArray:
    """CE90 (m) of 2-D Gaussians with covariances (N, 2, 2): the radius holding 90% of the probability."""
    c = np.asarray(cov_en, dtype=np.float64).reshape(-1, 2, 2)
    lam = np.linalg.eigvalsh(c)
    major = np.sqrt(np.maximum(lam[:, 1], 0.0))
    minor = np.sqrt(np.maximum(lam[:, 0], 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = np.where(major > 0.0, minor / major, 1.0)
    rhos, values = _ce90_table()
    return major * np.interp(rho, rhos, values)


def error_ellipse(cov_en: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """90% ellipse (semi-major m, semi-minor m, azimuth of the major axis deg from north) per (2, 2) covariance.

    ``cov_en`` is ordered (east, north).
    """
    c = np.asarray(cov_en, dtype=np.float64).reshape(-1, 2, 2)
    lam, vec = np.linalg.eigh(c)
    major_vec = vec[:, :, 1]
    azimuth = np.degrees(np.arctan2(major_vec[:, 0], major_vec[:, 1])) % 180.0
    semi_major = ELLIPSE90_FACTOR * np.sqrt(np.maximum(lam[:, 1], 0.0))
    semi_minor = ELLIPSE90_FACTOR * np.sqrt(np.maximum(lam[:, 0], 0.0))
    return semi_major, semi_minor, azimuth


@dataclass(frozen=True)
class _Poses:
    """Per-fix pose arrays."""

    origin: FloatArray  # (N, 3) ECEF
    h: FloatArray  # (N,)
    ned_to_ecef: FloatArray  # (N, 3, 3)
    cam_to_ned: FloatArray  # (N, 3, 3)

    @classmethod
    def build(cls, poses: CameraPose | Sequence[CameraPose], n: int) -> _Poses:
        plist = [poses] if isinstance(poses, CameraPose) else list(poses)
        if len(plist) not in (1, n):
            raise ValueError("give one pose, or one pose per pixel")
        origin = np.array([p.ecef() for p in plist])
        h = np.array([p.h_ellipsoid for p in plist])
        n2e = np.array([ned_to_ecef_matrix(p.lat, p.lon) for p in plist])
        c2n = np.array([p.R_cam_to_ned for p in plist])
        reps = n if len(plist) == 1 else 1
        return cls(
            np.repeat(origin, reps, axis=0),
            np.repeat(h, reps),
            np.repeat(n2e, reps, axis=0),
            np.repeat(c2n, reps, axis=0),
        )


@dataclass(frozen=True)
class _Rays:
    """Rays of every pixel with the camera moved and turned: ECEF origins (N, 3), heights (N,), directions."""

    origin: FloatArray
    h: FloatArray
    dirs: FloatArray


def _perturbed(poses: _Poses, rays_cam: FloatArray, dpos_ned: FloatArray, rot_ned: FloatArray) -> _Rays:
    """The rays with the camera moved by ``dpos_ned`` and turned by ``rot_ned`` (3x3, applied in NED)."""
    rays_ned = np.einsum("nij,nj->ni", poses.cam_to_ned, rays_cam)
    rays_ned = np.einsum("ij,nj->ni", rot_ned, rays_ned)
    dirs = np.einsum("nij,nj->ni", poses.ned_to_ecef, rays_ned)
    origin = poses.origin + np.einsum("nij,j->ni", poses.ned_to_ecef, dpos_ned)
    return _Rays(origin, poses.h - dpos_ned[2], dirs)


def _solve_together(sets: Sequence[_Rays], surface: Surface, max_range_m: float) -> list[GroundFix]:
    """Each set's fixes on one surface, solved in one call: the solver's steps are paid once for all sets."""
    fix = rays_to_ground(
        np.concatenate([r.origin for r in sets]),
        np.concatenate([r.h for r in sets]),
        np.concatenate([r.dirs for r in sets]),
        surface,
        max_range_m,
    )
    out = []
    start = 0
    for r in sets:
        part = slice(start, start + r.h.shape[0])
        out.append(
            GroundFix(fix.lat[part], fix.lon[part], fix.h[part], fix.range_m[part], fix.valid[part], fix.reason[part])
        )
        start = part.stop
    return out


def localize(
    poses: CameraPose | Sequence[CameraPose],
    intrinsics: Intrinsics,
    pixels: ArrayLike,
    surface: Surface,
    model: ErrorModel,
    max_range_m: float = DEFAULT_MAX_RANGE_M,
) -> tuple[GroundFix, FixUncertainty]:
    """Ground fixes of ``pixels`` with their error estimate; ``poses`` is one pose or one per pixel."""
    px = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    n = px.shape[0]
    p = _Poses.build(poses, n)
    zero = np.zeros(3)
    eye = np.eye(3)
    rays0 = intrinsics.pixels_to_rays(px)
    v = np.asarray(model.velocity_ned_mps, dtype=np.float64)
    w = np.radians(np.asarray(model.angular_rate_ned_dps, dtype=np.float64))
    tilt = math.radians(model.sigma_tilt_deg)
    heading = math.radians(model.sigma_heading_deg)
    # (position offset NED, rotation vector NED, pixel offset) per +1 sigma, on the surface itself.
    sources: list[tuple[FloatArray, FloatArray, FloatArray]] = [
        (np.array([model.sigma_horizontal_m, 0, 0]), zero, np.zeros(2)),
        (np.array([0, model.sigma_horizontal_m, 0]), zero, np.zeros(2)),
        (np.array([0, 0, model.sigma_vertical_m]), zero, np.zeros(2)),
        (zero, np.array([tilt, 0, 0]), np.zeros(2)),
        (zero, np.array([0, tilt, 0]), np.zeros(2)),
        (zero, np.array([0, 0, heading]), np.zeros(2)),
        (zero, zero, np.array([model.sigma_pixel, 0.0])),
        (zero, zero, np.array([0.0, model.sigma_pixel])),
        (v * model.sigma_time_s, w * model.sigma_time_s, np.zeros(2)),
    ]
    sets = [_perturbed(p, rays0, zero, eye)]
    for dpos, rotvec, dpix in sources:
        if not (np.any(dpos) or np.any(rotvec) or np.any(dpix)):
            continue
        for sign in (1.0, -1.0):
            rays = rays0 if not np.any(dpix) else intrinsics.pixels_to_rays(px + sign * dpix)
            sets.append(_perturbed(p, rays, sign * dpos, small_rotation(sign * rotvec)))
    base, *moved = _solve_together(sets, surface, max_range_m)
    pairs = list(zip(moved[0::2], moved[1::2], sets[1::2], sets[2::2], strict=True))
    if model.sigma_surface_m:  # the surface itself off by +-1 sigma: the base rays on two other surfaces
        dh = model.sigma_surface_m
        (up,) = _solve_together(sets[:1], surface.shifted(dh), max_range_m)
        (down,) = _solve_together(sets[:1], surface.shifted(-dh), max_range_m)
        pairs.append((up, down, sets[0], sets[0]))
    cov = np.zeros((n, 3, 3))
    defined = base.valid.copy()
    for plus, minus, plus_rays, minus_rays in pairs:
        defined &= plus.valid & minus.valid
        j = 0.5 * (
            (plus_rays.origin + plus.range_m[:, None] * plus_rays.dirs)
            - (minus_rays.origin + minus.range_m[:, None] * minus_rays.dirs)
        )
        cov += j[:, :, None] * j[:, None, :]

    enu = np.full((n, 3, 3), np.nan)
    ok = np.flatnonzero(defined)
    if ok.size:
        r = enu_to_ecef_matrices(base.lat[ok], base.lon[ok])
        enu[ok] = np.einsum("nji,njk,nkl->nil", r, cov[ok], r)
    ce90 = np.full(n, np.inf)
    le90 = np.full(n, np.inf)
    major = np.full(n, np.inf)
    minor = np.full(n, np.inf)
    azimuth = np.full(n, np.nan)
    if ok.size:
        ce90[ok] = ce90_from_cov2(enu[ok, :2, :2])
        le90[ok] = LE90_FACTOR * np.sqrt(np.maximum(enu[ok, 2, 2], 0.0))
        major[ok], minor[ok], azimuth[ok] = error_ellipse(enu[ok, :2, :2])
    return base, FixUncertainty(
        cov_enu=enu,
        ce90_m=ce90,
        le90_m=le90,
        ellipse_semi_major_m=major,
        ellipse_semi_minor_m=minor,
        ellipse_azimuth_deg=azimuth,
        defined=defined,
    )
