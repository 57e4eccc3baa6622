"""Ray to ground: the collinearity condition solved for the ground point, vectorized over many pixels.

Each pixel's ray X(s) = C + s * R_cam_to_ecef * r(pixel), s > 0, is intersected with the ground surface in
ECEF. A constant ellipsoidal height is solved in closed form on the ellipsoid (a + h, b + h) and refined by
Newton steps on the true geodetic height; a height grid is searched by marching along the ray from the
camera (first intersection, so a hill hides what lies behind it) and refined by the Illinois method.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shared.geometry.camera import Intrinsics
from shared.geometry.geodesy import WGS84_A, WGS84_B, WGS84_E2, ecef_to_geodetic, enu_to_ecef_matrices
from shared.geometry.projection import CameraPose
from shared.geometry.rotation import rotate
from shared.geometry.surface import EllipsoidHeight, HeightGrid, HomeAltitude, Surface

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

DEFAULT_MAX_RANGE_M = 20_000.0
HEIGHT_TOLERANCE_M = 1e-5
"""Convergence tolerance on |ray height - ground height|."""
MAX_NEWTON_STEPS = 6
FINAL_STEP_M = 0.05
"""Residual below which one Newton step lands within 1e-9 m, so its result is taken without re-checking."""
MAX_ILLINOIS_STEPS = 80
BOUND_MARGIN_M = 1.0
"""Slack around a grid's min/max heights for the march bounds (covers the closed-form start's few mm)."""


class FixReason(IntEnum):
    """Why a pixel got (or did not get) a ground fix."""

    OK = 0
    NO_RAY = 1
    """The pixel has no ray: not finite, or outside the distortion model's domain."""
    ABOVE_HORIZON = 2
    """The ray passes over the horizon without meeting the surface."""
    BEHIND_CAMERA = 3
    """The ray points away from the surface; its line meets the surface only behind the camera."""
    CAMERA_BELOW_SURFACE = 4
    """The projection centre is not above the surface."""
    BEYOND_MAX_RANGE = 5
    """The hit is farther than the allowed slant range (grazing rays)."""
    OUTSIDE_DEM = 6
    """The ray leaves the height grid (or meets a hole) before hitting it."""
    NOT_CONVERGED = 7
    """The iteration did not reach the height tolerance."""


@dataclass(frozen=True)
class GroundFix:
    """Per-pixel ground fixes: WGS84 position (ellipsoidal height), slant range, validity and reason.

    Invalid entries hold NaN coordinates; ``reason`` holds :class:`FixReason` codes.
    """

    lat: FloatArray
    lon: FloatArray
    h: FloatArray
    range_m: FloatArray
    valid: NDArray[np.bool_]
    reason: NDArray[np.uint8]

    def reason_names(self) -> list[str]:
        """Reason of each entry as a lower-case name."""
        names = {r.value: r.name.lower() for r in FixReason}
        return [names[int(c)] for c in self.reason]


def pixels_to_ground(
    pose: CameraPose,
    intrinsics: Intrinsics,
    pixels: ArrayLike,
    surface: Surface,
    max_range_m: float = DEFAULT_MAX_RANGE_M,
) -> GroundFix:
    """Ground fixes of distorted pixels (N, 2) seen from ``pose`` on ``surface``."""
    rays = intrinsics.pixels_to_rays(pixels)
    dirs = rotate(pose.r_cam_to_ecef(), rays)
    return rays_to_ground(pose.ecef(), np.array([pose.h_ellipsoid]), dirs, surface, max_range_m)


def rays_to_ground(
    origins_ecef: ArrayLike,
    origins_h: ArrayLike,
    dirs_ecef: ArrayLike,
    surface: Surface,
    max_range_m: float = DEFAULT_MAX_RANGE_M,
) -> GroundFix:
    """Intersect rays with ``surface``.

    ``origins_ecef`` (3,) or (N, 3) and their ellipsoidal heights ``origins_h`` (1,) or (N,); unit
    directions ``dirs_ecef`` (N, 3). NaN directions are refused with ``NO_RAY``.
    """
    d = np.asarray(dirs_ecef, dtype=np.float64).reshape(-1, 3)
    n = d.shape[0]
    c = np.broadcast_to(np.asarray(origins_ecef, dtype=np.float64).reshape(-1, 3), (n, 3))
    ch = np.broadcast_to(np.asarray(origins_h, dtype=np.float64).ravel(), (n,))
    reason = np.zeros(n, dtype=np.uint8)
    reason[~np.all(np.isfinite(d), axis=1)] = FixReason.NO_RAY
    s = np.full(n, np.nan)
    lat = np.full(n, np.nan)
    lon = np.full(n, np.nan)
    h = np.full(n, np.nan)
    if isinstance(surface, EllipsoidHeight | HomeAltitude):
        _solve_constant(c, ch, d, surface.height, s, reason, (lat, lon, h))
    else:
        _solve_grid(c, ch, d, surface, max_range_m, s, reason)
        ok = reason == FixReason.OK
        if ok.any():
            lat[ok], lon[ok], h[ok] = ecef_to_geodetic(c[ok] + s[ok, None] * d[ok])
    reason[(reason == FixReason.OK) & (s > max_range_m)] = FixReason.BEYOND_MAX_RANGE
    ok = reason == FixReason.OK
    for a in (s, lat, lon, h):
        a[~ok] = np.nan
    return GroundFix(lat=lat, lon=lon, h=h, range_m=s, valid=ok, reason=reason)


def _ellipsoid_hit(c: FloatArray, d: FloatArray, h: float) -> tuple[FloatArray, FloatArray, NDArray[np.uint8]]:
    """Forward hits with the ellipsoid of semi-axes (a + h, b + h): (s_first, s_exit, reason).

    ``s_first`` is the nearest positive root (entry from outside, or exit from inside), ``s_exit`` the far
    root; reason is ABOVE_HORIZON without a real root and BEHIND_CAMERA without a positive one.
    """
    scale = np.array([WGS84_A + h, WGS84_A + h, WGS84_B + h])
    u = c / scale
    w = d / scale
    qa = np.einsum("ij,ij->i", w, w)
    qb = np.einsum("ij,ij->i", u, w)
    qc = np.einsum("ij,ij->i", u, u) - 1.0
    disc = qb * qb - qa * qc
    reason = np.zeros(c.shape[0], dtype=np.uint8)
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.sqrt(np.maximum(disc, 0.0))
        # Stable near root s1 = qc / (-qb + root); far root s2 = (-qb + root) / qa.
        s_exit = (-qb + root) / qa
        s_near = qc / (-qb + root)
        s_first = np.where((qc > 0.0) & (qb < 0.0), s_near, s_exit)
        reason[disc < 0.0] = FixReason.ABOVE_HORIZON
        reason[(disc >= 0.0) & ~(s_first > 0.0)] = FixReason.BEHIND_CAMERA
    return s_first, s_exit, reason


def _solve_constant(
    c: FloatArray,
    ch: FloatArray,
    d: FloatArray,
    height: float,
    s: FloatArray,
    reason: NDArray[np.uint8],
    out: tuple[FloatArray, FloatArray, FloatArray],
) -> None:
    """Constant ellipsoidal height: closed-form start, then Newton on the geodetic height along the ray.

    The closed-form start is within ~1e-6 x height of the surface, so one Newton step is normally enough;
    once the residual is below ``FINAL_STEP_M`` that last step updates the geodetic coordinates to first
    order (its second-order error is below 1e-9 m) instead of converting again.
    """
    reason[(reason == FixReason.OK) & ~(ch > height)] = FixReason.CAMERA_BELOW_SURFACE
    idx = np.flatnonzero(reason == FixReason.OK)
    if idx.size == 0:
        return
    ci, di = (c, d) if idx.size == c.shape[0] else (c[idx], d[idx])  # no copies in the common case
    si, _, r0 = _ellipsoid_hit(ci, di, height)
    reason[idx] = r0
    hit = r0 == FixReason.OK
    if not hit.all():
        idx, ci, di, si = idx[hit], ci[hit], di[hit], si[hit]
        if idx.size == 0:
            return
    converged = np.zeros(ci.shape[0], dtype=bool)
    for i in range(MAX_NEWTON_STEPS):
        lat, lon, hh = ecef_to_geodetic(ci + si[:, None] * di)
        err = hh - height
        converged = np.abs(err) < HEIGHT_TOLERANCE_M
        if converged.all() or i == MAX_NEWTON_STEPS - 1:
            break
        basis = enu_to_ecef_matrices(lat, lon)
        slope = np.einsum("ij,ij->i", di, basis[:, :, 2])
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(converged, 0.0, -err / slope)
        si = si + step
        if np.abs(err).max() < FINAL_STEP_M:
            lat, lon, hh = _shift_geodetic(lat, lon, hh, basis, step[:, None] * di)
            converged = np.isfinite(step)
            break
    reason[idx[~converged]] = FixReason.NOT_CONVERGED
    s[idx] = si
    out[0][idx], out[1][idx], out[2][idx] = lat, lon, hh


def _shift_geodetic(
    lat: FloatArray, lon: FloatArray, h: FloatArray, basis: FloatArray, delta_ecef: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Geodetic coordinates moved by a small ECEF displacement (first order, exact to (|delta| / R)^2)."""
    east = np.einsum("ij,ij->i", delta_ecef, basis[:, :, 0])
    north = np.einsum("ij,ij->i", delta_ecef, basis[:, :, 1])
    up = np.einsum("ij,ij->i", delta_ecef, basis[:, :, 2])
    sin_phi = np.sin(np.radians(lat))
    w = np.sqrt(1.0 - WGS84_E2 * sin_phi * sin_phi)
    n_radius = WGS84_A / w
    m_radius = WGS84_A * (1.0 - WGS84_E2) / (w * w * w)
    dlat = np.degrees(north / (m_radius + h))
    dlon = np.degrees(east / ((n_radius + h) * np.cos(np.radians(lat))))
    return lat + dlat, lon + dlon, h + up


def _grid_residual(c: FloatArray, d: FloatArray, s: FloatArray, grid: HeightGrid) -> FloatArray:
    """Ray height minus ground height at distance s (NaN off the grid)."""
    lat, lon, hh = ecef_to_geodetic(c + s[:, None] * d)
    return hh - grid.height_at(lat, lon)


def _solve_grid(
    c: FloatArray,
    ch: FloatArray,
    d: FloatArray,
    grid: HeightGrid,
    max_range_m: float,
    s: FloatArray,
    reason: NDArray[np.uint8],
) -> None:
    """Height grid: march from the camera to the first sign change of the residual, then Illinois."""
    idx = np.flatnonzero(reason == FixReason.OK)
    if idx.size == 0:
        return
    ci, di, hi = c[idx], d[idx], ch[idx]
    code = np.zeros(idx.size, dtype=np.uint8)
    code[~(hi > grid.min_height)] = FixReason.CAMERA_BELOW_SURFACE
    # March between the shells of the highest and the lowest ground heights.
    top = grid.max_height + BOUND_MARGIN_M
    t_first, t_exit, t_reason = _ellipsoid_hit(ci, di, top)
    above_top = hi > top
    never_enters = (code == 0) & above_top & (t_reason != FixReason.OK)
    code[never_enters] = t_reason[never_enters]
    s_lo = np.where(above_top, t_first, 0.0)
    b_first, _, b_reason = _ellipsoid_hit(ci, di, grid.min_height - BOUND_MARGIN_M)
    hits_bottom = b_reason == FixReason.OK
    s_hi = np.where(hits_bottom, b_first, t_exit)
    end_code = np.where(hits_bottom, FixReason.NOT_CONVERGED, FixReason.ABOVE_HORIZON).astype(np.uint8)
    capped = s_hi > max_range_m
    s_hi = np.where(capped, max_range_m, s_hi)
    end_code[capped] = FixReason.BEYOND_MAX_RANGE
    code[(code == 0) & ~(s_lo < s_hi)] = end_code[(code == 0) & ~(s_lo < s_hi)]
    step = 0.5 * grid.cell_size_m / np.maximum(_horizontal_fraction(ci, di), 1e-3)

    s_a = s_lo.copy()
    g_a = np.full(idx.size, np.nan)
    start = np.flatnonzero(code == 0)
    if start.size:
        g_a[start] = _grid_residual(ci[start], di[start], s_a[start], grid)
        code[start[~np.isfinite(g_a[start])]] = FixReason.OUTSIDE_DEM
        code[start[g_a[start] <= 0.0]] = FixReason.CAMERA_BELOW_SURFACE
    s_b = np.full(idx.size, np.nan)
    g_b = np.full(idx.size, np.nan)
    marching = np.flatnonzero(code == 0)
    while marching.size:
        s_next = np.minimum(s_a[marching] + step[marching], s_hi[marching])
        g_next = _grid_residual(ci[marching], di[marching], s_next, grid)
        off = ~np.isfinite(g_next)
        hit = ~off & (g_next <= 0.0)
        end = ~off & ~hit & (s_next >= s_hi[marching])
        code[marching[off]] = FixReason.OUTSIDE_DEM
        code[marching[end]] = end_code[marching[end]]
        s_b[marching[hit]] = s_next[hit]
        g_b[marching[hit]] = g_next[hit]
        go = ~off & ~hit & ~end
        s_a[marching[go]] = s_next[go]
        g_a[marching[go]] = g_next[go]
        marching = marching[go]

    bracketed = np.flatnonzero(code == 0)
    s[idx] = _illinois(ci, di, grid, bracketed, s_a, g_a, s_b, g_b, code)
    reason[idx] = code


def _horizontal_fraction(c: FloatArray, d: FloatArray) -> FloatArray:
    """|horizontal component| of each unit direction at its origin (geocentric up is close enough)."""
    up = c / np.linalg.norm(c, axis=1)[:, None]
    v = np.einsum("ij,ij->i", d, up)
    return np.sqrt(np.maximum(1.0 - v * v, 0.0))


def _illinois(
    c: FloatArray,
    d: FloatArray,
    grid: HeightGrid,
    idx: NDArray[np.intp],
    s_a: FloatArray,
    g_a: FloatArray,
    s_b: FloatArray,
    g_b: FloatArray,
    code: NDArray[np.uint8],
) -> FloatArray:
    """Illinois (modified regula falsi) on brackets [s_a, s_b] with g_a > 0 >= g_b; returns roots."""
    out = np.full(c.shape[0], np.nan)
    sa, ga, sb, gb = s_a[idx], g_a[idx], s_b[idx], g_b[idx]
    root = sb.copy()
    done = np.abs(gb) < HEIGHT_TOLERANCE_M
    side = np.zeros(idx.size, dtype=np.int8)
    for _ in range(MAX_ILLINOIS_STEPS):
        work = np.flatnonzero(~done)
        if work.size == 0:
            break
        sm = sb[work] - gb[work] * (sb[work] - sa[work]) / (gb[work] - ga[work])
        gm = _grid_residual(c[idx[work]], d[idx[work]], sm, grid)
        root[work] = sm
        conv = np.abs(gm) < HEIGHT_TOLERANCE_M
        pos = gm > 0.0
        # Keep the bracket; halve the stale end's residual when the same end survives twice.
        new_a = work[pos]
        sa[new_a], ga[new_a] = sm[pos], gm[pos]
        stale_b = new_a[side[new_a] == 1]
        gb[stale_b] *= 0.5
        side[new_a] = 1
        new_b = work[~pos]
        sb[new_b], gb[new_b] = sm[~pos], gm[~pos]
        stale_a = new_b[side[new_b] == -1]
        ga[stale_a] *= 0.5
        side[new_b] = -1
        done[work[conv | ~np.isfinite(gm)]] = True
        code[idx[work[~np.isfinite(gm)]]] = FixReason.OUTSIDE_DEM
    code[idx[~done]] = FixReason.NOT_CONVERGED
    out[idx] = root
    return out
