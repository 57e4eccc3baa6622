"""Procedural ground rasters: materials, colour (BGR) albedo, surface temperature and a detail tile.

Rasters are north-up in the map frame: pixel (row r, column c) has its centre at map
x = x_min + (c + 0.5) * res, y = y_max - (r + 0.5) * res. Each raster comes as a pyramid (level L has
resolution res * 2**L) so that far ground is sampled without aliasing.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from enum import IntEnum
from typing import TYPE_CHECKING

import cv2
import numpy as np

from services.sim.world.layout import ROAD_WIDTH_M
from services.sim.world.mapframe import FloatArray

if TYPE_CHECKING:
    from services.sim.world.scene import World

logger = logging.getLogger(__name__)

TEXTURE_MARGIN_M = 60.0
DETAIL_TILE_PX = 512
DETAIL_RES_M = 0.02
SUN_AZIMUTH_DEG = 140.0
SUN_ELEVATION_DEG = 48.0
THERMAL_RES_FACTOR = 2
"""The temperature raster is this many times coarser than the albedo raster."""
THERMAL_DIFFUSION_M = 0.8
"""Heat spreads across material edges: the temperature raster is blurred by this (m, 1 sigma)."""


class Material(IntEnum):
    """Ground materials."""

    GRASS = 0
    DRY_GRASS = 1
    DIRT = 2
    WORN = 3
    ASPHALT = 4
    PAINT = 5
    CONCRETE = 6
    ROOF = 7


ALBEDO_BGR = {
    Material.GRASS: (58, 122, 74),
    Material.DRY_GRASS: (92, 152, 165),
    Material.DIRT: (88, 118, 146),
    Material.WORN: (78, 128, 112),
    Material.ASPHALT: (70, 71, 74),
    Material.PAINT: (222, 224, 226),
    Material.CONCRETE: (165, 168, 171),
    Material.ROOF: (120, 120, 124),
}
TEMPERATURE_C = {
    Material.GRASS: (17.0, 6.0),
    Material.DRY_GRASS: (18.5, 6.5),
    Material.DIRT: (19.5, 7.5),
    Material.WORN: (18.5, 7.0),
    Material.ASPHALT: (26.0, 12.0),
    Material.PAINT: (24.0, 11.0),
    Material.CONCRETE: (23.0, 10.0),
    Material.ROOF: (27.0, 5.0),
}
"""Surface temperature (day, night) in deg C: a mild spring day and its night."""


def sun_vector() -> FloatArray:
    """Unit vector towards the sun in map (east, north, up) axes."""
    az, el = np.radians(SUN_AZIMUTH_DEG), np.radians(SUN_ELEVATION_DEG)
    return np.array([np.sin(az) * np.cos(el), np.cos(az) * np.cos(el), np.sin(el)])


@dataclass
class GroundTextures:
    """The ground rasters of one world."""

    seed: int
    x_min: float
    y_max: float
    res: float
    albedo: list[np.ndarray]
    """BGR uint8 pyramid."""
    materials: np.ndarray
    detail: list[np.ndarray]
    """Tileable grey uint8 pyramid around 128 (level L at DETAIL_RES_M * 2**L)."""
    hillshade: np.ndarray
    """float32 relative sun illumination of the terrain at albedo level 0 (1 on flat ground)."""
    _thermal: dict[bool, list[np.ndarray]] = field(default_factory=dict)

    def to_pixels(self, x: FloatArray, y: FloatArray, level: int = 0) -> tuple[FloatArray, FloatArray]:
        """Map coordinates to fractional pixel coordinates of pyramid ``level`` (pixel centres at integers)."""
        r = self.res * (1 << level)
        return (x - self.x_min) / r - 0.5, (self.y_max - y) / r - 0.5

    def thermal(self, night: bool) -> list[np.ndarray]:
        """float32 surface temperature pyramid (deg C) at THERMAL_RES_FACTOR * res, built on first use."""
        if night not in self._thermal:
            self._thermal[night] = _thermal_pyramid(self, night)
        return self._thermal[night]


def fractal_noise(shape: tuple[int, int], rng: np.random.Generator, cells_px: tuple[float, ...]) -> np.ndarray:
    """Sum of smooth value-noise octaves (cell sizes in px), roughly in [-1, 1], float32.

    Octaves of 32 px and more are summed at a quarter of the resolution and upsampled once.
    """
    coarse_shape = (max(2, shape[0] // 4), max(2, shape[1] // 4))
    coarse = np.zeros(coarse_shape, dtype=np.float32)
    out = np.zeros(shape, dtype=np.float32)
    total = 0.0
    for cell in cells_px:
        target, scale = (coarse, 4.0) if cell >= 32 else (out, 1.0)
        th, tw = target.shape
        gh, gw = max(2, int(th * scale / cell) + 2), max(2, int(tw * scale / cell) + 2)
        grid = rng.uniform(-1.0, 1.0, (gh, gw)).astype(np.float32)
        w = float(cell) ** 0.5
        cv2.scaleAdd(cv2.resize(grid, (tw, th), interpolation=cv2.INTER_CUBIC), w, target, dst=target)
        total += w
    if np.any(coarse):
        cv2.add(out, cv2.resize(coarse, (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR), dst=out)
    out *= 1.0 / total
    return out


def _periodic_noise(rng: np.random.Generator, n: int, exponent: float) -> np.ndarray:
    """Tileable noise of spectrum 1/f**exponent, zero mean, unit std."""
    f = np.fft.fftfreq(n)
    fr = np.hypot(*np.meshgrid(f, f))
    fr[0, 0] = 1.0
    spec = (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))) / fr**exponent
    spec[0, 0] = 0.0
    img = np.real(np.fft.ifft2(spec))
    return ((img - img.mean()) / img.std()).astype(np.float32)


def _pyramid(img: np.ndarray, min_size: int = 64) -> list[np.ndarray]:
    levels = [img]
    while min(levels[-1].shape[:2]) >= 2 * min_size:
        levels.append(cv2.pyrDown(levels[-1]))
    return levels


class _Painter:
    """Draws map-frame shapes into a north-up raster."""

    SHIFT = 3

    def __init__(self, x_min: float, y_max: float, res: float) -> None:
        self.x_min, self.y_max, self.res = x_min, y_max, res

    def px(self, xy: FloatArray) -> np.ndarray:
        q = np.atleast_2d(xy)
        u = (q[:, 0] - self.x_min) / self.res - 0.5
        v = (self.y_max - q[:, 1]) / self.res - 0.5
        return np.round(np.column_stack([u, v]) * (1 << self.SHIFT)).astype(np.int32)

    def width(self, metres: float) -> int:
        return max(1, round(metres / self.res))

    def poly(self, img: np.ndarray, xy: FloatArray, value: int | tuple[int, ...]) -> None:
        cv2.fillPoly(img, [self.px(xy)], value, cv2.LINE_8, self.SHIFT)

    def line(
        self, img: np.ndarray, xy: FloatArray, value: int | tuple[int, ...], metres: float, closed: bool = False
    ) -> None:
        cv2.polylines(img, [self.px(xy)], closed, value, self.width(metres), cv2.LINE_8, self.SHIFT)


def _material_map(world: World, shape: tuple[int, int], painter: _Painter, rng: np.random.Generator) -> np.ndarray:
    lay = world.layout
    mat = np.full(shape, Material.GRASS, dtype=np.uint8)
    mat[fractal_noise(shape, rng, (900.0, 300.0, 80.0)) > 0.22] = Material.DRY_GRASS
    mat[fractal_noise(shape, rng, (500.0, 150.0, 40.0, 12.0)) > 0.42] = Material.DIRT
    paths = np.zeros(shape, dtype=np.uint8)
    for a in world.actors:
        if a.loop is not None and a.body.category.value == "person":
            painter.line(paths, a.loop.points, 1, 0.9, closed=True)
    mat[paths > 0] = Material.WORN
    lot = lay.parking
    painter.poly(mat, lot.corners(), int(Material.ASPHALT))
    for road in lay.roads:
        c = road.centreline
        painter.line(mat, c.points, int(Material.ASPHALT), road.width_m, closed=True)
        for side in (1.0, -1.0):
            painter.line(mat, c.offset(side * (road.width_m / 2 - 0.3)).points, int(Material.PAINT), 0.15, True)
        for s0 in np.arange(0.0, c.length - 3.0, 9.0):
            seg, _ = c.at(np.linspace(s0, s0 + 3.0, 4))
            painter.line(mat, seg, int(Material.PAINT), 0.15)
        for s in road.crossings_s:
            (p,), (d,) = c.at([s])
            n = np.array([-d[1], d[0]])
            for off in np.arange(-ROAD_WIDTH_M / 2 + 0.5, ROAD_WIDTH_M / 2 - 0.2, 1.0):
                centre = p + n * off
                quad = np.array(
                    [
                        centre + d * 1.5 + n * 0.25,
                        centre - d * 1.5 + n * 0.25,
                        centre - d * 1.5 - n * 0.25,
                        centre + d * 1.5 - n * 0.25,
                    ]
                )
                painter.poly(mat, quad, int(Material.PAINT))
    cl, sl = np.cos(lot.yaw_rad), np.sin(lot.yaw_rad)
    along, across = np.array([cl, sl]), np.array([-sl, cl])
    for k in range(int(lot.length // 2.8) + 1):
        a0 = -lot.length / 2 + k * 2.8
        for sign in (1.0, -1.0):
            p0 = np.array([lot.x, lot.y]) + along * a0 + across * sign * (lot.width / 2 - 0.3)
            painter.line(mat, np.array([p0, p0 - across * sign * 5.5]), int(Material.PAINT), 0.12)
    for b in lay.buildings:
        painter.poly(mat, b.corners(1.5), int(Material.CONCRETE))
        painter.poly(mat, b.corners(), int(Material.ROOF))
    return mat


def _hillshade(world: World, shape: tuple[int, int], x_min: float, y_max: float, res: float) -> np.ndarray:
    step = 8
    rows = np.arange(0, shape[0] + step, step)
    cols = np.arange(0, shape[1] + step, step)
    gx, gy = np.meshgrid(x_min + (cols + 0.5) * res, y_max - (rows + 0.5) * res)
    h = world.ground_height_map(gx.ravel(), gy.ravel()).reshape(gx.shape)
    h = np.where(np.isfinite(h), h, np.nanmean(h))
    dhdx = np.asarray(np.gradient(h, axis=1)) / (step * res)
    dhdy = -np.asarray(np.gradient(h, axis=0)) / (step * res)
    normal = np.stack([-dhdx, -dhdy, np.ones_like(h)], axis=-1)
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    sun = sun_vector()
    shade = (normal @ sun) / sun[2]
    coarse = np.clip(shade, 0.6, 1.3).astype(np.float32)
    return cv2.resize(coarse, (len(cols) * step, len(rows) * step), interpolation=cv2.INTER_LINEAR)[
        : shape[0], : shape[1]
    ]


def _albedo(mat: np.ndarray, shade: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    shape = mat.shape
    n = len(Material)
    base_lut = np.array([ALBEDO_BGR[Material(i)] for i in range(n)], dtype=np.float32)
    grass_lut = np.array(
        [1.0 if Material(i) in (Material.GRASS, Material.DRY_GRASS) else 0.0 for i in range(n)], dtype=np.float32
    )
    var_lut = np.where(grass_lut > 0, 0.16, 0.09).astype(np.float32)
    var_lut[Material.PAINT] = 0.03
    tone = fractal_noise(shape, rng, (200.0, 60.0, 16.0))
    tone *= np.take(grass_lut, mat)
    lum = fractal_noise(shape, rng, (6.0, 2.0))
    lum *= np.take(var_lut, mat)
    cv2.scaleAdd(fractal_noise(shape, rng, (400.0, 120.0)), 0.06, lum, dst=lum)
    lum += 1.0
    lum *= shade
    yellow = (-8.0, 14.0, 22.0)
    channels = []
    for c in range(3):
        ch = np.take(base_lut[:, c], mat)
        cv2.scaleAdd(tone, yellow[c], ch, dst=ch)
        ch *= lum
        channels.append(cv2.convertScaleAbs(ch))
    return cv2.merge(channels)


def _thermal_pyramid(tex: GroundTextures, night: bool) -> list[np.ndarray]:
    rng = np.random.default_rng([tex.seed, 11, int(night)])
    lut = np.array([TEMPERATURE_C[Material(i)][1 if night else 0] for i in range(len(Material))], np.float32)
    temp = lut[tex.materials]
    temp += 1.2 * fractal_noise(temp.shape, rng, (300.0, 60.0, 12.0))
    if not night:
        temp += 6.0 * (tex.hillshade - 1.0)
    h, w = temp.shape
    small = cv2.resize(temp, (w // THERMAL_RES_FACTOR, h // THERMAL_RES_FACTOR), interpolation=cv2.INTER_AREA)
    sigma_px = THERMAL_DIFFUSION_M / (tex.res * THERMAL_RES_FACTOR)
    return _pyramid(cv2.GaussianBlur(small, (0, 0), sigma_px))


def make_textures(world: World) -> GroundTextures:
    """Build the ground rasters of ``world`` (seeded by its config)."""
    cfg = world.cfg
    rng = np.random.default_rng([cfg.seed, 6])
    half = cfg.half_extent_m + TEXTURE_MARGIN_M
    n = int(np.ceil(2 * half / cfg.texture_resolution_m / 8.0)) * 8
    res = cfg.texture_resolution_m
    x_min, y_max = -n * res / 2, n * res / 2
    painter = _Painter(x_min, y_max, res)
    mat = _material_map(world, (n, n), painter, rng)
    shade = _hillshade(world, (n, n), x_min, y_max, res)
    albedo = _albedo(mat, shade, rng)
    tile = _periodic_noise(rng, DETAIL_TILE_PX, 1.1)
    detail0 = np.clip(128.0 + 16.0 * tile, 0, 255).astype(np.uint8)
    detail: list[np.ndarray] = [detail0]
    while detail[-1].shape[0] > 16:
        d = detail[-1]
        detail.append(cv2.resize(d, (d.shape[1] // 2, d.shape[0] // 2), interpolation=cv2.INTER_AREA))
    logger.info("ground textures %dx%d px at %.2f m", n, n, res)
    return GroundTextures(cfg.seed, x_min, y_max, res, _pyramid(albedo), mat, detail, shade)
