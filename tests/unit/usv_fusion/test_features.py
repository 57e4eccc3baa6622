"""Network inputs: fixed point count with virtual point sampling, canonical frame, context."""

from __future__ import annotations

import numpy as np

from services.usv_fusion.features import CONTEXT, N_POINTS, SCALE_M, target_inputs


def _scene() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(4)
    dense = rng.uniform([28.0, 38.0, 0.2], [32.0, 42.0, 3.0], (300, 3))
    sparse = rng.uniform([-10.5, -0.5, 0.3], [-9.5, 0.5, 1.3], (5, 3))
    single = np.array([[0.0, 50.0, 1.0]])
    xyz = np.concatenate([dense, sparse, single])
    labels = np.array([0] * 300 + [1] * 5 + [2])
    return xyz, rng.random(len(xyz)).astype(np.float32), labels


def test_every_target_gets_exactly_n_points_and_context() -> None:
    xyz, intensity, labels = _scene()
    inputs = target_inputs(xyz, intensity, labels, 3, np.zeros(2))
    assert inputs.points.shape == (3, N_POINTS, 4) and inputs.context.shape == (3, CONTEXT)
    assert np.isfinite(inputs.points).all() and np.isfinite(inputs.context).all()


def test_virtual_points_stay_inside_the_sparse_cluster() -> None:
    xyz, intensity, labels = _scene()
    pts = target_inputs(xyz, intensity, labels, 3, np.zeros(2)).points[1, :, :3] * SCALE_M
    assert len(np.unique(pts.round(4), axis=0)) > 5  # real points plus new virtual ones
    assert np.all(np.abs(pts[:, :2]) <= 0.75) and np.all((pts[:, 2] >= 0.3) & (pts[:, 2] <= 1.3))
    single = target_inputs(xyz, intensity, labels, 3, np.zeros(2)).points[2]
    assert np.allclose(single, single[0])


def test_canonical_frame_looks_along_the_line_of_sight() -> None:
    near_side = np.column_stack([np.full(40, 30.0), np.linspace(-2, 2, 40), np.ones(40)])
    far_side = near_side + np.array([4.0, 0.0, 0.0])
    cloud = np.concatenate([near_side, far_side])
    pts = target_inputs(cloud, np.zeros(80, np.float32), np.zeros(80, np.int64), 1, np.zeros(2)).points[0]
    assert np.ptp(pts[:, 0]) * SCALE_M > 3.5  # depth along x = away from the sensor
    rotated = cloud[:, [1, 0, 2]]  # the same target seen to the north
    again = target_inputs(rotated, np.zeros(80, np.float32), np.zeros(80, np.int64), 1, np.zeros(2)).points[0]
    assert np.allclose(np.sort(np.abs(pts[:, 0])), np.sort(np.abs(again[:, 0])), atol=1e-5)


def test_context_reports_range_count_and_extent() -> None:
    xyz, intensity, labels = _scene()
    ctx = target_inputs(xyz, intensity, labels, 3, np.zeros(2)).context
    assert abs(ctx[0, 0] * 100 - np.hypot(30, 40)) < 1.0
    assert ctx[0, 1] > ctx[1, 1] > ctx[2, 1]
    assert 4.0 < ctx[0, 2] * 20 < 6.0  # the 4 m square's diagonal-ish main extent


def test_same_view_same_inputs() -> None:
    xyz, intensity, labels = _scene()
    a = target_inputs(xyz, intensity, labels, 3, np.zeros(2))
    b = target_inputs(xyz, intensity, labels, 3, np.zeros(2))
    assert np.array_equal(a.points, b.points)
