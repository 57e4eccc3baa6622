"""The ground as a camera sees it: a coarse grid of pixels cast to the ground, upsampled into remap maps.

Every coarse node is a distorted pixel cast through :func:`shared.geometry.ground.pixels_to_ground` (the same
camera model and ground localization uses), so the lens distortion is built into the maps. Between nodes the
ground coordinates are interpolated bilinearly, then the texture pyramid is sampled with ``cv2.remap``.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import cv2
import numpy as np

from services.sim.world.rig import CameraView
from services.sim.world.scene import World
from shared.geometry.camera import Intrinsics
from shared.geometry.ground import pixels_to_ground

logger = logging.getLogger(__name__)

FAR_RANGE_M = 6000.0
"""Ground rays that miss the height grid are continued to a flat plane up to this range."""
EARTH_RADIUS_M = 6_371_000.0


class _NodeGrid:
    """Coarse pixel nodes of an image and the remap that interpolates node values to every pixel."""

    def __init__(self, intrinsics: Intrinsics, step: int) -> None:
        w, h = intrinsics.width, intrinsics.height
        self.cols = math.ceil((w - 1) / step) + 1
        self.rows = math.ceil((h - 1) / step) + 1
        us, vs = np.meshgrid(np.arange(self.cols) * step, np.arange(self.rows) * step)
        self.pixels = np.column_stack([us.ravel(), vs.ravel()]).astype(np.float64)
        self.rays = intrinsics.pixels_to_rays(self.pixels)
        fu, fv = np.meshgrid(np.arange(w, dtype=np.float32) / step, np.arange(h, dtype=np.float32) / step)
        self.map_u, self.map_v = fu, fv
        self.step = step

    def upsample(self, values: np.ndarray) -> np.ndarray:
        """Node values (rows, cols, C<=4) to every pixel, bilinear."""
        return cv2.remap(values, self.map_u, self.map_v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


class GroundView:
    """Casts the coarse nodes of views of one camera to the ground, caching node grids per zoom."""

    def __init__(self, world: World, step: int = 16) -> None:
        self.world = world
        self.step = step
        self._grids: dict[Intrinsics, _NodeGrid] = {}

    def _grid(self, intrinsics: Intrinsics) -> _NodeGrid:
        grid = self._grids.get(intrinsics)
        if grid is None:
            if len(self._grids) > 8:
                self._grids.clear()
            grid = self._grids[intrinsics] = _NodeGrid(intrinsics, self.step)
        return grid

    def nodes(self, view: CameraView) -> GroundNodes:
        """Ground geometry at the coarse nodes of ``view``."""
        grid = self._grid(view.intrinsics)
        pose = view.pose
        fix = pixels_to_ground(pose, view.intrinsics, grid.pixels, self.world.ground, max_range_m=FAR_RANGE_M)
        x = np.full(len(grid.pixels), np.nan)
        y = np.full(len(grid.pixels), np.nan)
        if fix.valid.any():
            x[fix.valid], y[fix.valid] = self.world.frame.to_map(fix.lat[fix.valid], fix.lon[fix.valid])
        ned = grid.rays @ pose.R_cam_to_ned.T
        cam_x, cam_y = (float(v) for v in self.world.frame.to_map(pose.lat, pose.lon))
        agl = max(1.0, view.platform.h - view.platform.home_h)
        down = ned[:, 2]
        miss = ~fix.valid
        if miss.any():
            gamma = math.radians(float(self.world.frame.convergence_deg(cam_x, cam_y)))
            c, s = math.cos(gamma), math.sin(gamma)
            east = c * ned[:, 1] - s * ned[:, 0]
            north = s * ned[:, 1] + c * ned[:, 0]
            horiz = np.maximum(np.hypot(east, north), 1e-9)
            reach = np.where(down > 1e-6, agl / np.maximum(down, 1e-6), FAR_RANGE_M)
            reach = np.minimum(reach * horiz, FAR_RANGE_M)
            x[miss] = cam_x + east[miss] / horiz[miss] * reach[miss]
            y[miss] = cam_y + north[miss] / horiz[miss] * reach[miss]
        shape = (grid.rows, grid.cols)
        gx, gy = x.reshape(shape), y.reshape(shape)
        du = np.hypot(np.gradient(gx, axis=1), np.gradient(gy, axis=1)) / grid.step
        dv = np.hypot(np.gradient(gx, axis=0), np.gradient(gy, axis=0)) / grid.step
        fp = np.maximum(np.maximum(du, dv), 1e-4)
        horizon = down.reshape(shape) - math.sin(math.sqrt(2.0 * agl / EARTH_RADIUS_M))
        return GroundNodes(grid, gx, gy, np.log2(fp), horizon, np.hypot(gx - cam_x, gy - cam_y), (cam_x, cam_y))


@dataclass(frozen=True)
class GroundNodes:
    """Ground seen at the coarse nodes of one view: map coordinates, footprint, horizon and range."""

    grid: _NodeGrid
    x: np.ndarray
    """(rows, cols) map east (m)."""
    y: np.ndarray
    """(rows, cols) map north (m)."""
    log2_footprint: np.ndarray
    """(rows, cols) log2 of one pixel's ground footprint (m), its longer side."""
    horizon: np.ndarray
    """(rows, cols) ray's down component minus the horizon dip's: > 0 on the ground, < 0 in the sky."""
    range_m: np.ndarray
    """(rows, cols) horizontal distance from the camera (m)."""
    camera_xy: tuple[float, float]

    @property
    def has_sky(self) -> bool:
        """True if some node looks over the horizon."""
        return bool((self.horizon < 0).any())

    def ground_stat(self, values: np.ndarray, q: float) -> float:
        """Percentile ``q`` of node values over ground nodes."""
        ground = self.horizon > 0
        return float(np.percentile(values[ground], q)) if ground.any() else float("nan")

    def upsample(self, *channels: np.ndarray) -> np.ndarray:
        """Node arrays (rows, cols), up to four, to (H, W[, C]) float32 per-pixel values."""
        stacked = np.dstack(channels).astype(np.float32) if len(channels) > 1 else channels[0].astype(np.float32)
        return self.grid.upsample(stacked)
