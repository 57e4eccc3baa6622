"""Clustering: ours and the four baseline families on small synthetic clouds."""

from __future__ import annotations

import numpy as np
import pytest

from services.usv_fusion.clustering import cluster, merge_elevated, relabel
from services.usv_fusion.config import BaselineParams, ClusterMethod, ClusterParams

SMALL_SCALE = BaselineParams(
    euclid_radius_m=1.0,
    euclid_radius_per_m=0.015,
    dbscan_eps_m=1.5,
    dbscan_min_points=3,
    graph_k=8,
    graph_max_edge_m=1.5,
    graph_inconsistency=3.0,
    meanshift_bandwidth_m=3.0,
)
"""Baseline parameters for clouds a few metres across (the defaults suit whole harbour scans)."""


def _blobs(rng: np.random.Generator) -> np.ndarray:
    a = rng.uniform([18.5, -0.8, 0.5], [21.5, 0.8, 1.5], (60, 3))
    b = rng.uniform([18.5, 7.2, 0.5], [21.5, 8.8, 1.5], (60, 3))
    lone = np.array([[60.0, 60.0, 1.0]])
    return np.concatenate([a, b, lone])


@pytest.mark.parametrize("method", list(ClusterMethod))
def test_each_method_separates_two_blobs_and_drops_a_lone_point(method: ClusterMethod) -> None:
    xyz = _blobs(np.random.default_rng(0))
    labels = cluster(method, xyz, np.zeros((len(xyz), 2)), ClusterParams(), baselines=SMALL_SCALE)
    assert labels[-1] == -1
    first, second = labels[:60], labels[60:120]
    assert len(set(first)) == 1 and len(set(second)) == 1
    assert first[0] != second[0] and first[0] >= 0


def test_relabel_numbers_by_first_appearance_and_drops_small() -> None:
    out = relabel(np.array([7, 7, 3, 3, 3, 9, -1]), min_points=2)
    assert out.tolist() == [0, 0, 1, 1, 1, -1, -1]


def test_radius_grows_with_range() -> None:
    params = ClusterParams(min_points=1)
    gap = 2.0
    for distance, joined in ((10.0, False), (95.0, True)):
        xyz = np.array([[distance, 0.0, 1.0], [distance, 0.3, 1.0], [distance, gap, 1.0], [distance, gap + 0.3, 1.0]])
        labels = cluster(ClusterMethod.BEV, xyz, np.zeros((len(xyz), 2)), params)
        assert bool(labels[0] == labels[2]) == joined


def test_mast_fragment_joins_its_hull() -> None:
    params = ClusterParams(min_points=1)
    hull = np.column_stack([np.linspace(40, 60, 40), np.zeros(40), np.full(40, 1.0)])
    mast = np.column_stack([np.full(5, 50.0), np.full(5, 6.0), np.linspace(8, 12, 5)])
    buoy = np.array([[50.0, 30.0, 0.6], [50.2, 30.0, 0.9]])
    xyz = np.concatenate([hull, mast, buoy])
    labels = np.array([0] * 40 + [1] * 5 + [2] * 2)
    out = merge_elevated(xyz, labels, params, water_m=0.2)
    assert len(set(out[:45])) == 1
    assert out[-1] != out[0]
