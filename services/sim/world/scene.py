"""The seeded world: ground, layout and actors, and each actor's state as a pure function of time."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from services.sim.world.actors import ActorKind, Body, Category, person_body, vehicle_body
from services.sim.world.config import WorldConfig
from services.sim.world.layout import LANE_OFFSET_M, Layout, make_layout
from services.sim.world.mapframe import FloatArray, MapFrame
from services.sim.world.paths import Loop, Motion, Stop, fillet_polygon, plan_motion
from services.sim.world.terrain import ground_height, make_ground
from shared.geometry.surface import Surface

if TYPE_CHECKING:
    from services.sim.world.texture import GroundTextures

logger = logging.getLogger(__name__)

PERSON_SPEED_MPS = (1.0, 2.0)
OUTER_ROAD_SPEED_MPS = (11.0, 17.0)
INNER_ROAD_SPEED_MPS = (6.0, 10.0)
VEHICLE_ACCEL_MPS2 = 1.8
VEHICLE_BRAKE_MPS2 = 2.5
VEHICLE_LATERAL_MPS2 = 2.2
STOP_BEFORE_CROSSING_M = 7.5
MIN_VEHICLE_GAP_M = 14.0
GROUND_MARGIN_M = 150.0
"""The height grid reaches this far beyond the world's square."""


@dataclass(frozen=True)
class Actor:
    """One actor: its body and how it moves (along a loop with a delay) or where it stands."""

    id: int
    body: Body
    loop: Loop | None = None
    motion: Motion | None = None
    delay_s: float = 0.0
    parked_xy: tuple[float, float] = (0.0, 0.0)
    parked_yaw_rad: float = 0.0

    @property
    def moving(self) -> bool:
        """True for actors that travel (walkers, driven vehicles); False for parked vehicles."""
        return self.motion is not None


@dataclass(frozen=True, slots=True)
class ActorState:
    """Where an actor is and how it moves at one instant."""

    id: int
    kind: ActorKind
    category: Category
    x: float
    """Map east (m)."""
    y: float
    """Map north (m)."""
    lat: float
    lon: float
    h: float
    """Height of its ground contact point above the WGS84 ellipsoid (m)."""
    ve: float
    """Velocity east (m/s, true)."""
    vn: float
    """Velocity north (m/s, true)."""
    speed: float
    heading_deg: float
    """Body heading, degrees clockwise from true north, in [0, 360)."""
    yaw_map_rad: float
    """Body heading in the map frame: angle of the forward axis from map east, counter-clockwise."""
    length: float
    width: float
    height: float
    active: bool
    """Walking or engine running (drives thermal signature)."""


@dataclass(frozen=True)
class WorldState:
    """All actors at time ``t`` (seconds of world time)."""

    t: float
    actors: tuple[ActorState, ...]


class World:
    """A world built deterministically from a :class:`WorldConfig`."""

    def __init__(self, cfg: WorldConfig) -> None:
        self.cfg = cfg
        rng = np.random.default_rng([cfg.seed, 1])
        self.frame = MapFrame(cfg.origin_lat, cfg.origin_lon)
        self.ground: Surface = make_ground(
            self.frame, cfg.half_extent_m + GROUND_MARGIN_M, cfg.dem_spacing_m, cfg.origin_h, cfg.relief_m, rng
        )
        self.layout: Layout = make_layout(cfg, np.random.default_rng([cfg.seed, 2]))
        actors: list[Actor] = []
        actors += _vehicles(cfg, self.layout, np.random.default_rng([cfg.seed, 3]), first_id=1)
        actors += _parked(cfg, self.layout, np.random.default_rng([cfg.seed, 4]), first_id=len(actors) + 1)
        actors += _people(cfg, self.layout, np.random.default_rng([cfg.seed, 5]), first_id=len(actors) + 1)
        self.actors: tuple[Actor, ...] = tuple(actors)
        logger.info(
            "world seed %d: %d actors, %d buildings at (%.5f, %.5f)",
            cfg.seed,
            len(actors),
            len(self.layout.buildings),
            cfg.origin_lat,
            cfg.origin_lon,
        )

    @cached_property
    def textures(self) -> GroundTextures:
        """Ground albedo, temperature and detail rasters (built on first use)."""
        from services.sim.world.texture import make_textures

        return make_textures(self)

    def ground_height(self, lat: ArrayLike, lon: ArrayLike) -> FloatArray:
        """Ground height above the ellipsoid at WGS84 points."""
        return ground_height(self.ground, lat, lon)

    def ground_height_map(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """Ground height above the ellipsoid at map points."""
        lat, lon = self.frame.to_geodetic(x, y)
        return ground_height(self.ground, lat, lon)

    def body(self, actor_id: int) -> Body:
        """Body of an actor by id."""
        return self.actors[actor_id - 1].body

    def state_at(self, t: float) -> WorldState:
        """Every actor's state at world time ``t`` (a pure function of ``t`` and the config)."""
        n = len(self.actors)
        xy = np.zeros((n, 2))
        tan = np.zeros((n, 2))
        speed = np.zeros(n)
        for i, a in enumerate(self.actors):
            if a.motion is None or a.loop is None:
                xy[i] = a.parked_xy
                tan[i] = (math.cos(a.parked_yaw_rad), math.sin(a.parked_yaw_rad))
                continue
            tau = t - a.delay_s
            p, d = a.loop.at(a.motion.s_at(tau))
            xy[i], tan[i] = p[0], d[0]
            speed[i] = float(a.motion.speed_at(tau))
        if n == 0:
            return WorldState(t, ())
        lat, lon = self.frame.to_geodetic(xy[:, 0], xy[:, 1])
        h = ground_height(self.ground, lat, lon)
        gamma = np.radians(self.frame.convergence_deg(xy[:, 0], xy[:, 1]))
        azimuth = np.arctan2(tan[:, 0], tan[:, 1]) + gamma
        states = tuple(
            ActorState(
                id=a.id,
                kind=a.body.kind,
                category=a.body.category,
                x=float(xy[i, 0]),
                y=float(xy[i, 1]),
                lat=float(lat[i]),
                lon=float(lon[i]),
                h=float(h[i]),
                ve=float(speed[i] * math.sin(azimuth[i])),
                vn=float(speed[i] * math.cos(azimuth[i])),
                speed=float(speed[i]),
                heading_deg=float(math.degrees(azimuth[i]) % 360.0),
                yaw_map_rad=float(math.atan2(tan[i, 1], tan[i, 0])),
                length=a.body.length,
                width=a.body.width,
                height=a.body.height,
                active=a.moving,
            )
            for i, a in enumerate(self.actors)
        )
        return WorldState(t, states)


@lru_cache(maxsize=4)
def get_world(cfg: WorldConfig) -> World:
    """The world of ``cfg``, built once per process."""
    return World(cfg)


def _min_window_distance(motion: Motion, window_s: float) -> float:
    """Least distance travelled in any time window of ``window_s`` (the closest a platoon follower gets)."""
    t = np.arange(0.0, motion.period, 0.2)
    return float(np.min(motion.s_at(t + window_s) - motion.s_at(t)))


def _vehicles(cfg: WorldConfig, layout: Layout, rng: np.random.Generator, first_id: int) -> list[Actor]:
    """Platoons on every lane of every ring road; followers replay the leader's profile later in time."""
    actors: list[Actor] = []
    if cfg.vehicles_per_route == 0:
        return actors
    for r_idx, road in enumerate(layout.roads):
        centre = road.centreline
        cross_pts = [centre.at(s)[0][0] for s in road.crossings_s]
        for lane in (centre.offset(LANE_OFFSET_M), centre.reversed().offset(LANE_OFFSET_M)):
            lo, hi = OUTER_ROAD_SPEED_MPS if r_idx == 0 else INNER_ROAD_SPEED_MPS
            stops = []
            for p in cross_pts:
                s_cross = float(np.argmin(((lane.points - p) ** 2).sum(axis=1)) * lane.ds)
                stops.append(Stop((s_cross - STOP_BEFORE_CROSSING_M) % lane.length, float(rng.uniform(3, 8))))
            motion = plan_motion(
                lane,
                float(rng.uniform(lo, hi)),
                VEHICLE_ACCEL_MPS2,
                VEHICLE_BRAKE_MPS2,
                VEHICLE_LATERAL_MPS2,
                tuple(stops),
            )
            kinds = rng.choice(
                [ActorKind.CAR, ActorKind.VAN, ActorKind.TRUCK], cfg.vehicles_per_route, p=[0.6, 0.25, 0.15]
            )
            bodies = [vehicle_body(rng, ActorKind(k)) for k in kinds]
            need = max(b.length for b in bodies) + MIN_VEHICLE_GAP_M
            n = len(bodies)
            while n > 1 and _min_window_distance(motion, motion.period / n) < need:
                n -= 1
            phase = float(rng.uniform(0, motion.period))
            for i, body in enumerate(bodies[:n]):
                actors.append(Actor(first_id + len(actors), body, lane, motion, phase + i * motion.period / n))
    return actors


def _parked(cfg: WorldConfig, layout: Layout, rng: np.random.Generator, first_id: int) -> list[Actor]:
    """Vehicles standing in the parking lot's two rows of stalls."""
    lot = layout.parking
    stall_w, depth = 2.8, 5.5
    per_row = int(lot.length // stall_w)
    slots = [(row, k) for row in (0, 1) for k in range(per_row)]
    n = min(cfg.n_parked, len(slots))
    chosen: list[int] = [int(i) for i in rng.choice(len(slots), n, replace=False)] if n else []
    c, s = math.cos(lot.yaw_rad), math.sin(lot.yaw_rad)
    actors: list[Actor] = []
    for idx in chosen:
        row, k = slots[idx]
        along = -lot.length / 2 + (k + 0.5) * stall_w
        across = (1 if row else -1) * (lot.width / 2 - depth / 2 - 0.3)
        x = lot.x + c * along - s * across
        y = lot.y + s * along + c * across
        nose_out = rng.random() < 0.5
        yaw = lot.yaw_rad + math.pi / 2 * (1 if row else -1) + (math.pi if nose_out else 0.0)
        body = vehicle_body(rng, ActorKind.CAR if rng.random() < 0.75 else ActorKind.VAN)
        actors.append(Actor(first_id + len(actors), body, parked_xy=(x, y), parked_yaw_rad=yaw))
    return actors


def _walk_loop(layout: Layout, rng: np.random.Generator, extent: float, near_mast: bool) -> Loop | None:
    """A closed walk of a few waypoints around a home point, clear of buildings, or None.

    ``near_mast`` puts the home 45-110 m in front of the mast, so the fixed camera has near targets.
    """
    mast = np.array(layout.mast_xy)
    ahead = -mast / (np.linalg.norm(mast) or 1.0)
    side = np.array([-ahead[1], ahead[0]])
    for _ in range(30):
        if near_mast:
            home = mast + ahead * rng.uniform(45.0, 110.0) + side * rng.uniform(-40.0, 40.0)
        else:
            home = rng.uniform(-0.85 * extent, 0.85 * extent, 2)
        if layout.in_building(home, 3.0)[0] or layout.road_distance(home[None, :])[0] < 6.0:
            continue
        m = int(rng.integers(4, 8))
        ang = np.sort(rng.uniform(0, 2 * np.pi, m))
        rad = rng.uniform(12.0, 55.0, m)
        way = home + np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
        loop = Loop.from_points(fillet_polygon(way, 2.0), 0.5)
        if np.abs(loop.points).max() > 0.95 * extent or layout.in_building(loop.points, 1.0).any():
            continue
        return loop
    return None


def _people(cfg: WorldConfig, layout: Layout, rng: np.random.Generator, first_id: int) -> list[Actor]:
    """Walkers on closed strolls, some with a companion walking beside them."""
    actors: list[Actor] = []
    made = 0
    n_near = cfg.n_people // 6
    while made < cfg.n_people:
        loop = _walk_loop(layout, rng, cfg.half_extent_m, near_mast=made < n_near)
        if loop is None:
            break
        n_stops = int(rng.integers(0, 3))
        stops = tuple(Stop(float(rng.uniform(0, loop.length)), float(rng.uniform(3, 25))) for _ in range(n_stops))
        motion = plan_motion(loop, float(rng.uniform(*PERSON_SPEED_MPS)), 0.7, 1.0, 0.5, stops)
        delay = float(rng.uniform(0, motion.period))
        actors.append(Actor(first_id + len(actors), person_body(rng), loop, motion, delay))
        made += 1
        if made < cfg.n_people and rng.random() < cfg.group_fraction:
            side = loop.offset(-0.8)
            if not layout.in_building(side.points, 0.5).any():
                scaled = Motion(motion.times, motion.arcs * (side.length / loop.length), side.length)
                actors.append(Actor(first_id + len(actors), person_body(rng), side, scaled, delay))
                made += 1
    return actors
