"""Ray-cast geometry: occlusion, sparsity with range, beam layouts, partner labels."""

from __future__ import annotations

import numpy as np

from services.sim.harbour.config import HDL32_ANGLES_DEG, VLP16_ANGLES_DEG, LidarModel
from services.sim.harbour.labels import USV_IDS, WATER
from services.sim.harbour.records import ScanPair
from tests.unit.sim.harbour.harbour_scenes import buoy, flat_config, make_world


def _counts(pair: ScanPair, usv: str = "usv_a") -> dict[int, int]:
    return {o.object_id: o.points[usv] for o in pair.objects}


def test_obstacle_behind_another_gets_no_points() -> None:
    blocked = _counts(make_world([buoy(10, (20.0, 0.0)), buoy(11, (40.0, 0.0)), buoy(12, (0.0, 40.0))]).pair(0.0))
    free = _counts(make_world([buoy(11, (40.0, 0.0)), buoy(12, (0.0, 40.0))]).pair(0.0))
    assert blocked[10] > 0
    assert blocked[11] == 0
    assert free[11] > 0
    assert abs(free[11] - free[12]) <= 0.2 * free[12]
    assert blocked[12] == free[12]


def test_points_thin_out_with_range() -> None:
    spots = {10: (10.0, 0.0), 11: (0.0, 20.0), 12: (-40.0, 0.0), 13: (0.0, -80.0)}
    pair = make_world([buoy(k, xy, radius=1.0, height=3.0) for k, xy in spots.items()]).pair(0.0)
    counts = [_counts(pair)[k] for k in sorted(spots)]
    assert counts == sorted(counts, reverse=True)
    assert len(set(counts)) == 4
    assert counts[0] > 8 * counts[2] > 0


def test_beam_count_and_elevations_follow_the_layout() -> None:
    obstacles = [buoy(10, (15.0, 0.0), radius=1.5, height=4.0), buoy(11, (0.0, 12.0), radius=1.5, height=4.0)]
    seen = {}
    for model, angles in ((LidarModel.VLP16, VLP16_ANGLES_DEG), (LidarModel.HDL32, HDL32_ANGLES_DEG)):
        scan = make_world(obstacles, config=flat_config(model)).pair(0.0).scan_of("usv_a")
        assert scan.beams == len(angles)
        assert scan.rays == len(angles) * 1800
        xyz = scan.cloud.xyz[scan.cloud.labels != WATER].astype(np.float64)
        elevation = np.degrees(np.arctan2(xyz[:, 2], np.hypot(xyz[:, 0], xyz[:, 1])))
        nearest = np.min(np.abs(elevation[:, None] - np.asarray(angles)[None, :]), axis=1)
        assert np.all(nearest < 0.01)
        seen[len(angles)] = int(np.sum(scan.cloud.labels == 10))
    assert seen[32] > seen[16] > 0


def test_partner_usv_is_labelled_with_its_own_id() -> None:
    pair = make_world([], partner=(12.0, 0.0)).pair(0.0)
    a, b = pair.scan_of("usv_a"), pair.scan_of("usv_b")
    partner = pair.partner_of("usv_a")
    assert partner.object_id == USV_IDS[1] == b.usv_id
    assert partner.points["usv_a"] == int(np.sum(a.cloud.labels == USV_IDS[1])) > 0
    assert int(np.sum(b.cloud.labels == USV_IDS[0])) > 0
    assert pair.partner_of("usv_b").object_id == a.usv_id


def test_partner_points_lie_on_the_partner() -> None:
    pair = make_world([], partner=(12.0, 3.0)).pair(0.0)
    scan = pair.scan_of("usv_a")
    pts = scan.points_enu()[scan.cloud.labels == USV_IDS[1]]
    assert np.all(pair.partner_of("usv_a").contains(pts, margin=1e-3))


def test_scene_mesh_holds_every_labelled_triangle() -> None:
    world = make_world([buoy(10, (20.0, 0.0))], partner=(12.0, 0.0))
    mesh = world.scene_mesh(0, world.snapshot(0.0))
    labels = mesh.triangle["labels"].numpy()
    assert set(np.unique(labels)) == {WATER, USV_IDS[0], USV_IDS[1], 10}
    assert mesh.triangle.indices.shape[0] == labels.shape[0]
    bounds = mesh.vertex.positions.numpy()
    assert bounds[:, 0].max() > 90.0 and bounds[:, 2].max() > 1.0
