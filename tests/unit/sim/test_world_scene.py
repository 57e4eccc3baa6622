"""The world: reproducible from its seed, actors on the ground at realistic speeds, consistent kinematics."""

from __future__ import annotations

import math

import numpy as np

from services.sim.world.actors import ActorKind
from services.sim.world.config import WorldConfig
from services.sim.world.scene import World
from shared.geometry.geodesy import LocalOrigin, geodetic_to_enu
from shared.geometry.surface import EllipsoidHeight, HeightGrid


def test_same_seed_same_world_other_seed_other_world(small_world: World, small_cfg: WorldConfig) -> None:
    again = World(small_cfg)
    other = World(small_cfg.model_copy(update={"seed": 12}))
    for t in (0.0, 17.3, 400.0):
        assert small_world.state_at(t) == again.state_at(t)
    a = [(s.x, s.y) for s in small_world.state_at(5.0).actors]
    b = [(s.x, s.y) for s in other.state_at(5.0).actors]
    assert a != b


def test_population_and_ground(small_world: World, small_cfg: WorldConfig) -> None:
    kinds = {a.body.kind for a in small_world.actors}
    assert kinds >= {ActorKind.PERSON, ActorKind.CAR}
    assert isinstance(small_world.ground, HeightGrid)
    st = small_world.state_at(12.0)
    h = small_world.ground_height([s.lat for s in st.actors], [s.lon for s in st.actors])
    assert np.allclose(h, [s.h for s in st.actors], atol=1e-9)
    origin_h = float(small_world.ground_height(small_cfg.origin_lat, small_cfg.origin_lon))
    assert abs(origin_h - small_cfg.origin_h) < 1e-6


def test_flat_world_uses_constant_ellipsoid_height(small_cfg: WorldConfig) -> None:
    w = World(small_cfg.model_copy(update={"relief_m": 0.0, "n_people": 2}))
    assert isinstance(w.ground, EllipsoidHeight)
    assert all(s.h == small_cfg.origin_h for s in w.state_at(3.0).actors)


def test_speeds_within_ranges(small_world: World) -> None:
    times = np.arange(0.0, 300.0, 0.5)
    speeds = np.array([[s.speed for s in small_world.state_at(t).actors] for t in times])
    for i, a in enumerate(small_world.actors):
        v = speeds[:, i]
        if not a.moving:
            assert v.max() == 0.0
            continue
        cruise = np.percentile(v, 90)
        if a.body.kind is ActorKind.PERSON:
            assert v.max() <= 2.0 + 1e-6 and 0.9 <= cruise <= 2.0
        else:
            assert v.max() <= 20.0 + 1e-6 and 3.0 <= cruise <= 20.0
        assert (v < 0.05).any() or a.body.kind is ActorKind.PERSON  # vehicles stop at crossings


def test_velocity_heading_match_true_motion(small_world: World) -> None:
    t, dt = 40.0, 0.01
    before, now, after = (small_world.state_at(t + d) for d in (-dt, 0.0, dt))
    origin = LocalOrigin(now.actors[0].lat, now.actors[0].lon, now.actors[0].h)
    for b, s, a in zip(before.actors, now.actors, after.actors, strict=True):
        if s.speed < 0.5:
            continue
        e = geodetic_to_enu([b.lat, a.lat], [b.lon, a.lon], [b.h, a.h], origin)
        ve, vn = (e[1, :2] - e[0, :2]) / (2 * dt)
        assert math.hypot(ve - s.ve, vn - s.vn) < 0.05 * s.speed + 0.02
        assert abs(((math.degrees(math.atan2(s.ve, s.vn)) - s.heading_deg) + 180) % 360 - 180) < 1e-6


def test_platoon_vehicles_never_overlap(small_world: World) -> None:
    lanes: dict[int, list[int]] = {}
    for i, a in enumerate(small_world.actors):
        if a.loop is not None and a.body.kind is not ActorKind.PERSON:
            lanes.setdefault(id(a.loop), []).append(i)
    assert lanes
    for t in np.arange(0.0, 200.0, 0.5):
        st = small_world.state_at(t).actors
        for members in lanes.values():
            for j, p in enumerate(members):
                for q in members[j + 1 :]:
                    gap = math.hypot(st[p].x - st[q].x, st[p].y - st[q].y)
                    assert gap > (st[p].length + st[q].length) / 2


def test_config_refuses_unknown_fields() -> None:
    try:
        WorldConfig(seed=1, colour="red")  # type: ignore[call-arg]
    except ValueError:
        return
    raise AssertionError("unknown field accepted")
