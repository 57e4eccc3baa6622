"""Reproducibility, label correctness and ground truth of random harbour scenes."""

from __future__ import annotations

import numpy as np
import pytest

from services.sim.harbour import HarbourConfig, HarbourWorld, SeaConfig, SeaState, point_bin
from services.sim.harbour.labels import FIRST_OBSTACLE_ID, LAND, USV_IDS, WATER, ObjectKind
from services.sim.harbour.records import Scan, ScanPair


@pytest.fixture(scope="module")
def choppy_pair() -> tuple[HarbourWorld, ScanPair]:
    world = HarbourWorld(HarbourConfig(sea=SeaConfig(state=SeaState.CHOPPY)), 11)
    return world, world.pair(3.0)


def _labels(scan: Scan) -> np.ndarray:
    assert scan.cloud.labels is not None
    return scan.cloud.labels


def _same(a: ScanPair, b: ScanPair) -> bool:
    clouds = all(
        np.array_equal(x.cloud.xyz, y.cloud.xyz) and np.array_equal(_labels(x), _labels(y))
        for x, y in zip(a.scans, b.scans, strict=True)
    )
    return clouds and a.record() == b.record()


def test_same_seed_same_pair_whatever_came_before() -> None:
    first = HarbourWorld(HarbourConfig(), 5)
    first.pair(1.0)
    assert _same(first.pair(2.0), HarbourWorld(HarbourConfig(), 5).pair(2.0))
    assert not _same(first.pair(2.0), HarbourWorld(HarbourConfig(), 6).pair(2.0))


def test_labelled_points_lie_in_their_objects_box(choppy_pair: tuple[HarbourWorld, ScanPair]) -> None:
    _, pair = choppy_pair
    checked = 0
    for scan in pair.scans:
        enu = scan.points_enu()
        for obj in pair.objects:
            mine = _labels(scan) == obj.object_id
            assert np.all(obj.contains(enu[mine], margin=0.1)), (scan.usv, obj.object_id)
            checked += int(mine.sum())
    assert checked > 1000


def test_water_and_land_labels(choppy_pair: tuple[HarbourWorld, ScanPair]) -> None:
    world, pair = choppy_pair
    assert world.layout.coast is not None
    for scan in pair.scans:
        enu = scan.points_enu()
        land = enu[_labels(scan) == LAND]
        assert np.all(world.layout.coast.water_margin(land[:, :2]) < 0.5)
        water = enu[_labels(scan) == WATER]
        assert water.shape[0] > 50
        height = world.waves.height(water[:, :2], pair.t_s)
        assert np.median(np.abs(water[:, 2] - height)) < 0.3
        assert np.all(world.layout.coast.water_margin(water[:, :2]) > -0.5)


def test_truth_counts_match_the_labels(choppy_pair: tuple[HarbourWorld, ScanPair]) -> None:
    world, pair = choppy_pair
    ids = [o.object_id for o in pair.objects]
    assert ids[:2] == list(USV_IDS)
    assert all(i >= FIRST_OBSTACLE_ID for i in ids[2:])
    for scan in pair.scans:
        for obj in pair.objects:
            assert obj.points[scan.usv] == int(np.sum(_labels(scan) == obj.object_id))
    for obj in pair.objects:
        back = world.frame.to_enu(obj.center_wgs84)
        np.testing.assert_allclose(back, obj.center_enu, atol=1e-6)
        record = obj.record()
        for usv, seen in record["seen_by"].items():
            assert seen["bin"] == point_bin(obj.points[usv])


def test_object_sizes_and_speeds_are_in_range() -> None:
    world = HarbourWorld(HarbourConfig(), 21)
    limits = {
        ObjectKind.BUOY: (0.5, 2.0, 0.0),
        ObjectKind.SMALL_BOAT: (3.0, 8.0, 5.0),
        ObjectKind.VESSEL: (15.0, 60.0, 2.0),
        ObjectKind.USV: (2.0, 4.0, 2.5),
    }
    kinds = set()
    for obj in world.truth(world.snapshot(0.0), ()):
        low, high, speed = limits[obj.kind]
        assert low - 0.05 <= obj.size[0] <= high + 0.05, obj
        assert np.hypot(*obj.velocity_enu[:2]) <= speed + 1e-9
        kinds.add(obj.kind)
    assert kinds == set(limits)


def test_truth_velocity_matches_motion() -> None:
    world = HarbourWorld(HarbourConfig(sea=SeaConfig(significant_wave_height_m=0.0)), 4)
    before = world.truth(world.snapshot(10.0), ())
    after = world.truth(world.snapshot(10.1), ())
    moving = 0
    for a, b in zip(before, after, strict=True):
        step = (np.asarray(b.center_enu[:2]) - np.asarray(a.center_enu[:2])) / 0.1
        mean_velocity = (np.asarray(a.velocity_enu[:2]) + np.asarray(b.velocity_enu[:2])) / 2
        np.testing.assert_allclose(step, mean_velocity, atol=0.05)
        moving += int(np.hypot(*mean_velocity) > 0.3)
    assert moving >= 3


def test_bodies_start_on_open_water() -> None:
    for seed in range(15):
        world = HarbourWorld(HarbourConfig(), seed)
        assert world.layout.coast is not None
        starts = np.array([body.path.start_xy for body in world.layout.bodies])
        margins = world.layout.coast.water_margin(starts)
        halves = np.array([body.length / 2 for body in world.layout.bodies])
        assert np.all(margins > halves)
