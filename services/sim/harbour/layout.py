"""Seeded layout of a harbour scene: coast, the two USVs and their paths, buoys, boats and vessels."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from services.sim.harbour.bodies import Body, Path
from services.sim.harbour.coast import Coast
from services.sim.harbour.config import HarbourConfig, Range, UsvConfig
from services.sim.harbour.labels import FIRST_OBSTACLE_ID, USV_IDS, ObjectKind
from services.sim.harbour.meshes import Mesh, box, cone, cylinder, hull, merge, sphere

logger = logging.getLogger(__name__)

_TRIES = 200
_LOOP_SAMPLES = 24
_GAP_M = 3.0


@dataclass(frozen=True)
class Layout:
    """Everything in the scene: ``bodies[0]`` and ``bodies[1]`` are the USVs, then the obstacles; the coast."""

    bodies: tuple[Body, ...]
    coast: Coast | None


def build_layout(config: HarbourConfig, rng: np.random.Generator) -> Layout:
    """Draw a scene: USVs near the origin, a coast beyond them, obstacles around their midpoint."""
    scene = config.scene
    usv_xy = _usv_positions(scene.usv_separation_m, rng)
    mid = usv_xy.mean(axis=0)
    coast = _coast(scene.quay_distance_m, usv_xy, mid, rng) if scene.quay else None
    placed: list[tuple[NDArray[np.float64], float]] = []
    bodies: list[Body] = []
    for index, (usv, xy) in enumerate(zip(config.usvs, usv_xy, strict=True)):
        body = _usv(usv, USV_IDS[index], xy, coast, rng)
        bodies.append(body)
        placed.append((xy, body.length / 2 + 2.0))
    mix = scene.obstacles
    kinds = (
        [ObjectKind.VESSEL] * mix.vessels + [ObjectKind.SMALL_BOAT] * mix.small_boats + [ObjectKind.BUOY] * mix.buoys
    )
    next_id = FIRST_OBSTACLE_ID
    for kind in kinds:
        shape, mesh, length, beam, reflectivity = _obstacle_shape(kind, rng)
        xy = _free_spot(mid, scene.area_radius_m, length / 2, placed, coast, rng)
        if xy is None:
            logger.info("no free water for a %s of %.1f m; left out", kind, length)
            continue
        speed_range = mix.vessel_speed_m_s if kind == ObjectKind.VESSEL else mix.small_boat_speed_m_s
        moving = kind != ObjectKind.BUOY and rng.uniform() < mix.moving_fraction
        speed = float(rng.uniform(*speed_range)) if moving else 0.0
        path = _loop_path(xy, speed, length, coast, rng)
        bodies.append(Body(next_id, kind, shape, mesh, length, beam, reflectivity, path))
        placed.append((xy, length / 2))
        next_id += 1
    return Layout(bodies=tuple(bodies), coast=coast)


def _usv_positions(separation: Range, rng: np.random.Generator) -> NDArray[np.float64]:
    first = _in_disc(np.zeros(2), 15.0, rng)
    bearing = rng.uniform(0.0, 2 * math.pi)
    distance = rng.uniform(*separation)
    return np.stack([first, first + distance * np.array([math.cos(bearing), math.sin(bearing)])])


def _coast(distance: Range, usv_xy: NDArray[np.float64], mid: NDArray[np.float64], rng: np.random.Generator) -> Coast:
    for _ in range(_TRIES):
        toward = rng.uniform(0.0, 2 * math.pi)
        normal = np.array([math.cos(toward), math.sin(toward)])
        coast = Coast.random(mid + rng.uniform(*distance) * normal, toward - math.pi / 2, rng)
        if np.all(coast.water_margin(usv_xy) > 20.0):
            return coast
    raise ValueError("cannot place a coast 20 m clear of both USVs; widen quay_distance_m")


def _in_disc(center: NDArray[np.float64], radius: float, rng: np.random.Generator) -> NDArray[np.float64]:
    r = radius * math.sqrt(rng.uniform())
    a = rng.uniform(0.0, 2 * math.pi)
    return center + r * np.array([math.cos(a), math.sin(a)])


def _free_spot(
    center: NDArray[np.float64],
    radius: float,
    half_length: float,
    placed: list[tuple[NDArray[np.float64], float]],
    coast: Coast | None,
    rng: np.random.Generator,
) -> NDArray[np.float64] | None:
    for _ in range(_TRIES):
        xy = _in_disc(center, radius, rng)
        if coast is not None and float(coast.water_margin(xy)) < half_length + _GAP_M:
            continue
        if all(np.hypot(*(xy - other)) > half_length + r + _GAP_M for other, r in placed):
            return xy
    return None


def _loop_path(
    xy: NDArray[np.float64], speed: float, length: float, coast: Coast | None, rng: np.random.Generator
) -> Path:
    """A circle through ``xy`` that stays on open water, or rest when ``speed`` is 0."""
    yaw = float(rng.uniform(-math.pi, math.pi))
    start = (float(xy[0]), float(xy[1]))
    if speed == 0.0:
        return Path(start_xy=start, yaw0=yaw, speed=0.0)
    radius = float(rng.uniform(max(15.0, 3 * length), max(200.0, 6 * length)))
    sign = 1.0 if rng.uniform() < 0.5 else -1.0
    for _ in range(8):
        path = Path(start_xy=start, yaw0=yaw, speed=speed, turn_rate=sign * speed / radius)
        if coast is None or _loop_on_water(path, length, coast):
            return path
        radius *= 0.6
    logger.info("no circular path on open water from %s; the body stays at rest", start)
    return Path(start_xy=start, yaw0=yaw, speed=0.0)


def _loop_on_water(path: Path, length: float, coast: Coast) -> bool:
    period = 2 * math.pi / abs(path.turn_rate)
    points = np.array([path.state(t)[0] for t in np.linspace(0.0, period, _LOOP_SAMPLES, endpoint=False)])
    return bool(np.all(coast.water_margin(points) > length / 2 + _GAP_M))


def _usv(
    usv: UsvConfig, object_id: int, xy: NDArray[np.float64], coast: Coast | None, rng: np.random.Generator
) -> Body:
    length = usv.hull_length_m if usv.hull_length_m is not None else float(rng.uniform(2.0, 4.0))
    mesh, head = usv_mesh(length, usv.lidar.mount_height_m, usv.lidar.mount_forward_m)
    speed = float(rng.uniform(*usv.speed_m_s))
    path = _loop_path(xy, speed, length, coast, rng)
    if path.speed == 0.0 and speed > 0.0:
        path = Path(start_xy=path.start_xy, yaw0=path.yaw0, speed=speed)
    return Body(
        object_id=object_id,
        kind=ObjectKind.USV,
        shape="usv",
        mesh=mesh,
        length=length,
        beam=0.42 * length,
        reflectivity=float(rng.uniform(0.45, 0.7)),
        path=path,
        head_triangles=head,
    )


def usv_mesh(length: float, mount_height: float, mount_forward: float) -> tuple[Mesh, int]:
    """A USV hull with a cabin, a mast and the LiDAR head at the mount point; returns (mesh, head triangles)."""
    beam = 0.42 * length
    freeboard, cabin_h = 0.4, 0.3
    if mount_height < freeboard + cabin_h + 0.2:
        raise ValueError(f"LiDAR mount height {mount_height} m is below the USV's cabin top")
    head = cylinder(0.052, mount_height - 0.04, mount_height + 0.035, (mount_forward, 0.0), resolution=12)
    mesh = merge(
        [
            hull(length, beam, freeboard, 0.2, bow_fraction=0.35),
            box([0.35 * length, 0.6 * beam, cabin_h], [-0.05 * length, 0.0, freeboard + cabin_h / 2]),
            cylinder(0.03, freeboard + cabin_h, mount_height - 0.04, (mount_forward, 0.0), resolution=8),
            head,
        ]
    )
    return mesh, head.n_triangles


def _obstacle_shape(kind: ObjectKind, rng: np.random.Generator) -> tuple[str, Mesh, float, float, float]:
    """Shape name, mesh, length, beam and reflectivity of a new obstacle of ``kind``."""
    if kind == ObjectKind.BUOY:
        shape, mesh, size = _buoy(rng)
        return shape, mesh, size, size, float(rng.uniform(0.5, 0.9))
    if kind == ObjectKind.SMALL_BOAT:
        length = float(rng.uniform(3.0, 8.0))
        beam = length * float(rng.uniform(0.33, 0.42))
        shape, mesh = _small_boat(length, beam, rng)
        return shape, mesh, length, beam, float(rng.uniform(0.3, 0.8))
    length = float(rng.uniform(15.0, 60.0))
    beam = length * float(rng.uniform(0.18, 0.26))
    shape, mesh = _vessel(length, beam, rng)
    return shape, mesh, length, beam, float(rng.uniform(0.2, 0.6))


def _buoy(rng: np.random.Generator) -> tuple[str, Mesh, float]:
    shape = str(rng.choice(["cylinder", "sphere", "cone"]))
    if shape == "sphere":
        radius = float(rng.uniform(0.25, 1.0))
        return shape, sphere(radius, [0.0, 0.0, 0.3 * radius]), 2 * radius
    radius = float(rng.uniform(0.25, 0.75))
    height = float(rng.uniform(0.5, 2.0))
    if shape == "cylinder":
        return shape, cylinder(radius, -0.3 * height, height), 2 * radius
    base = 0.4 * height
    return shape, merge([cylinder(radius, -0.3 * height, base), cone(radius, height - base, base)]), 2 * radius


def _small_boat(length: float, beam: float, rng: np.random.Generator) -> tuple[str, Mesh]:
    freeboard = float(rng.uniform(0.5, 1.0))
    parts = [hull(length, beam, freeboard, float(rng.uniform(0.25, 0.5)), bow_fraction=float(rng.uniform(0.25, 0.4)))]
    if rng.uniform() < 0.6:
        cabin_h = float(rng.uniform(0.8, 1.6))
        parts.append(box([0.3 * length, 0.7 * beam, cabin_h], [-0.1 * length, 0.0, freeboard + cabin_h / 2]))
        return "cabin_boat", merge(parts)
    console_h = float(rng.uniform(0.6, 1.0))
    parts.append(box([0.12 * length, 0.3 * beam, console_h], [0.0, 0.0, freeboard + console_h / 2]))
    return "open_boat", merge(parts)


def _vessel(length: float, beam: float, rng: np.random.Generator) -> tuple[str, Mesh]:
    freeboard = float(rng.uniform(1.5, 1.5 + 0.06 * length))
    draft = float(rng.uniform(1.0, 3.0))
    house_h = float(rng.uniform(3.0, 10.0))
    house_l = 0.2 * length
    house_x = -0.5 * length + 0.6 * house_l
    parts = [
        hull(length, beam, freeboard, draft, bow_fraction=float(rng.uniform(0.15, 0.3))),
        box([house_l, 0.8 * beam, house_h], [house_x, 0.0, freeboard + house_h / 2]),
    ]
    top = freeboard + house_h
    parts.append(cylinder(0.08 * beam, top, top + float(rng.uniform(2.0, 6.0)), (house_x, 0.0), resolution=12))
    return ("cargo_vessel" if length > 35 else "work_vessel"), merge(parts)
