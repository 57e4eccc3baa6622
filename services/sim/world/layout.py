"""The static scene: ring roads with lanes and zebra crossings, buildings, a parking lot, the mast site."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from services.sim.world.config import WorldConfig
from services.sim.world.mapframe import FloatArray
from services.sim.world.paths import Loop, fillet_polygon

logger = logging.getLogger(__name__)

ROAD_WIDTH_M = 7.0
LANE_OFFSET_M = ROAD_WIDTH_M / 4.0


@dataclass(frozen=True)
class Road:
    """A two-lane ring road: its centreline and crossings (arc lengths along the centreline)."""

    centreline: Loop
    width_m: float
    crossings_s: tuple[float, ...]


@dataclass(frozen=True)
class Building:
    """A flat-roofed box standing on the ground."""

    x: float
    y: float
    length: float
    width: float
    height: float
    yaw_rad: float
    """Rotation of the length axis from map east, counter-clockwise."""
    roof_bgr: tuple[int, int, int]
    wall_bgr: tuple[int, int, int]

    def corners(self, margin: float = 0.0) -> FloatArray:
        """(4, 2) footprint corners in the map frame, counter-clockwise."""
        return rectangle(self.x, self.y, self.length + 2 * margin, self.width + 2 * margin, self.yaw_rad)


@dataclass(frozen=True)
class ParkingLot:
    """An asphalt rectangle with parking stalls along its length."""

    x: float
    y: float
    length: float
    width: float
    yaw_rad: float

    def corners(self) -> FloatArray:
        """(4, 2) corners in the map frame."""
        return rectangle(self.x, self.y, self.length, self.width, self.yaw_rad)


@dataclass(frozen=True)
class Layout:
    """Everything that does not move."""

    roads: tuple[Road, ...]
    buildings: tuple[Building, ...]
    parking: ParkingLot
    mast_xy: tuple[float, float]
    half_extent_m: float

    def in_building(self, xy: FloatArray, margin: float = 0.0) -> np.ndarray:
        """Mask of map points (N, 2) inside any building footprint grown by ``margin``."""
        q = np.atleast_2d(xy)
        inside = np.zeros(len(q), dtype=bool)
        for b in self.buildings:
            c, s = math.cos(b.yaw_rad), math.sin(b.yaw_rad)
            dx, dy = q[:, 0] - b.x, q[:, 1] - b.y
            along = c * dx + s * dy
            across = -s * dx + c * dy
            inside |= (np.abs(along) <= b.length / 2 + margin) & (np.abs(across) <= b.width / 2 + margin)
        return inside

    def road_distance(self, xy: FloatArray) -> FloatArray:
        """Distance (m) from map points (N, 2) to the nearest road centreline."""
        return np.min([r.centreline.distance_to(xy) for r in self.roads], axis=0)


def rectangle(x: float, y: float, length: float, width: float, yaw_rad: float) -> FloatArray:
    """Corners (4, 2) of a rectangle centred at (x, y) with its length along ``yaw_rad``."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=np.float64) * [length / 2, width / 2]
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + [x, y]


def _ring(rng: np.random.Generator, n: int, r_lo: float, r_hi: float, fillet: float) -> Loop:
    ang = np.arange(n) * (2 * np.pi / n) + rng.uniform(-0.25, 0.25, n) * (2 * np.pi / n)
    rad = rng.uniform(r_lo, r_hi, n)
    poly = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    return Loop.from_points(fillet_polygon(poly, fillet), 0.5)


def _crossings(rng: np.random.Generator, loop: Loop, n: int) -> tuple[float, ...]:
    """Crossings on straight stretches, spread along the loop."""
    kappa = np.abs(loop.curvature(6.0))
    straight = np.flatnonzero(kappa < 1e-3)
    picks: list[float] = []
    for q in range(n):
        lo, hi = q * loop.length / n, (q + 1) * loop.length / n
        cand = straight[(straight * loop.ds >= lo + 20) & (straight * loop.ds < hi - 20)]
        if cand.size:
            picks.append(float(rng.choice(cand) * loop.ds))
    return tuple(picks)


def make_layout(cfg: WorldConfig, rng: np.random.Generator) -> Layout:
    """Place roads, crossings, a parking lot, buildings and the mast, all from ``rng``."""
    e = cfg.half_extent_m
    outer = _ring(rng, 8, 0.68 * e, 0.80 * e, 0.09 * e)
    inner = _ring(rng, 6, 0.26 * e, 0.34 * e, 0.06 * e)
    roads = (
        Road(outer, ROAD_WIDTH_M, _crossings(rng, outer, 2)),
        Road(inner, ROAD_WIDTH_M, _crossings(rng, inner, 1)),
    )
    mast = (-0.88 * e, -0.62 * e)
    lot_angle = rng.uniform(0, 2 * np.pi)
    lot_r = 0.52 * e
    parking = ParkingLot(
        x=lot_r * math.cos(lot_angle),
        y=lot_r * math.sin(lot_angle),
        length=min(48.0, 0.14 * e),
        width=26.0,
        yaw_rad=lot_angle + math.pi / 2,
    )
    provisional = Layout(roads, (), parking, mast, e)
    buildings: list[Building] = []
    tries = 0
    while len(buildings) < cfg.n_buildings and tries < 200 * max(1, cfg.n_buildings):
        tries += 1
        b = Building(
            x=rng.uniform(-0.92 * e, 0.92 * e),
            y=rng.uniform(-0.92 * e, 0.92 * e),
            length=rng.uniform(10.0, 32.0),
            width=rng.uniform(8.0, 18.0),
            height=rng.uniform(3.0, 12.0),
            yaw_rad=rng.uniform(0, np.pi),
            roof_bgr=tuple(int(c) for c in rng.integers(70, 170, 3)),  # type: ignore[arg-type]
            wall_bgr=tuple(int(c) for c in rng.integers(120, 210, 3)),  # type: ignore[arg-type]
        )
        radius = 0.5 * math.hypot(b.length, b.width)
        centre = np.array([[b.x, b.y]])
        if provisional.road_distance(centre)[0] < radius + ROAD_WIDTH_M / 2 + 6.0:
            continue
        if math.hypot(b.x - parking.x, b.y - parking.y) < radius + 0.5 * math.hypot(parking.length, 26.0) + 6:
            continue
        if math.hypot(b.x - mast[0], b.y - mast[1]) < radius + 70.0:
            continue
        if any(math.hypot(b.x - o.x, b.y - o.y) < radius + 0.5 * math.hypot(o.length, o.width) + 8 for o in buildings):
            continue
        buildings.append(b)
    logger.debug("layout: %d buildings after %d tries", len(buildings), tries)
    return Layout(roads, tuple(buildings), parking, mast, e)
