"""The ground: a smooth relief sampled on a latitude/longitude height grid (a stand-in DEM).

The grid is a :class:`shared.geometry.surface.HeightGrid` (ellipsoidal heights, bilinear between nodes), the
very surface localization intersects rays with, so ground truth and inversion share one ground. A world
without relief uses :class:`shared.geometry.surface.EllipsoidHeight` instead.
"""

from __future__ import annotations

import logging

import numpy as np
from numpy.typing import ArrayLike

from services.sim.world.mapframe import FloatArray, MapFrame
from shared.geometry.surface import EllipsoidHeight, HeightGrid, Surface

logger = logging.getLogger(__name__)

N_WAVES = 6


def make_ground(
    frame: MapFrame,
    half_extent_m: float,
    spacing_m: float,
    origin_h: float,
    relief_m: float,
    rng: np.random.Generator,
) -> Surface:
    """Ground of a world: a random smooth relief of ``relief_m`` peak-to-peak, ``origin_h`` at the origin."""
    if relief_m == 0.0:
        return EllipsoidHeight(origin_h)
    waves = [
        (rng.uniform(180.0, 700.0), rng.uniform(0.0, 2 * np.pi), rng.uniform(0.0, 2 * np.pi), rng.uniform(0.4, 1.0))
        for _ in range(N_WAVES)
    ]
    tilt = rng.normal(0.0, 4e-4 * relief_m, size=2)
    lat_s, lon_s = frame.to_geodetic([-half_extent_m, half_extent_m], [-half_extent_m, half_extent_m])
    lat_n, lon_n = frame.to_geodetic([-half_extent_m, half_extent_m], [half_extent_m, half_extent_m])
    lat_lo, lat_hi = float(min(lat_s.min(), lat_n.min())), float(max(lat_s.max(), lat_n.max()))
    lon_lo, lon_hi = float(min(lon_s.min(), lon_n.min())), float(max(lon_s.max(), lon_n.max()))
    dlat = spacing_m / 111_000.0
    dlon = dlat / np.cos(np.radians(frame.lat0))
    rows = int(np.ceil((lat_hi - lat_lo) / dlat)) + 1
    cols = int(np.ceil((lon_hi - lon_lo) / dlon)) + 1
    glat, glon = np.meshgrid(lat_lo + dlat * np.arange(rows), lon_lo + dlon * np.arange(cols), indexing="ij")
    x, y = frame.to_map(glat, glon)
    relief = _relief(x, y, waves)
    span = float(relief.max() - relief.min()) or 1.0
    heights = relief * (relief_m / span) + tilt[0] * x + tilt[1] * y
    grid = HeightGrid(heights, lat_lo, lon_lo, dlat, float(dlon))
    shift = origin_h - float(grid.height_at(frame.lat0, frame.lon0)[0])
    logger.debug("height grid %dx%d nodes, %.1f m relief", rows, cols, relief_m)
    return grid.shifted(shift)


def _relief(x: FloatArray, y: FloatArray, waves: list[tuple[float, float, float, float]]) -> FloatArray:
    out = np.zeros_like(x)
    for wavelength, angle, phase, amp in waves:
        k = 2 * np.pi / wavelength
        out += amp * np.cos(k * (np.cos(angle) * x + np.sin(angle) * y) + phase)
    return out


def ground_height(surface: Surface, lat: ArrayLike, lon: ArrayLike) -> FloatArray:
    """Ellipsoidal ground height at WGS84 points (NaN outside a height grid)."""
    la = np.asarray(lat, dtype=np.float64)
    if isinstance(surface, HeightGrid):
        return surface.height_at(la, np.asarray(lon, dtype=np.float64)).reshape(la.shape)
    return np.full(la.shape, surface.height)
