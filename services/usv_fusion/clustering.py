"""Point-cloud clustering: ours (horizontal, range-adaptive Euclidean) and the four baseline families.

Every method returns one label per point, ``-1`` for noise (clusters under ``min_points``), clusters
numbered 0..K-1 in order of first appearance.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree
from scipy.spatial import cKDTree

from services.usv_fusion.config import BaselineParams, ClusterMethod, ClusterParams

logger = logging.getLogger(__name__)

Labels = NDArray[np.int64]


def relabel(labels: NDArray[np.integer], min_points: int) -> Labels:
    """Renumber clusters 0..K-1 by first appearance, turning those under ``min_points`` into noise (-1)."""
    labels = np.asarray(labels, dtype=np.int64)
    out = np.full(labels.shape, -1, dtype=np.int64)
    valid = labels >= 0
    if not valid.any():
        return out
    uniq, first, inverse, counts = np.unique(labels[valid], return_index=True, return_inverse=True, return_counts=True)
    keep = counts >= min_points
    order = np.argsort(first[keep])
    new_ids = np.full(uniq.shape, -1, dtype=np.int64)
    new_ids[np.flatnonzero(keep)[order]] = np.arange(int(keep.sum()))
    out[valid] = new_ids[inverse]
    return out


def _components(n: int, i: NDArray[np.integer], j: NDArray[np.integer]) -> NDArray[np.int64]:
    graph = coo_matrix((np.ones(len(i), dtype=np.int8), (i, j)), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return labels.astype(np.int64)


def _cells(
    pts: NDArray[np.float64], ranges: NDArray[np.float64], radius_m: float, radius_per_m: float
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """Occupied cells, a third of the local radius wide by 10 m range band: each point's cell, the cells' mean
    positions and their nearest ranges."""
    band = np.minimum(np.floor(ranges / 10.0), 15).astype(np.int64)
    size = (radius_m + radius_per_m * 10.0 * band) / 3.0
    grid = np.floor(pts / size[:, None]).astype(np.int64) + (1 << 19)
    key = band << 60
    for d in range(pts.shape[1]):
        key |= (grid[:, d] & ((1 << 20) - 1)) << (40 - 20 * d)
    _, inverse = np.unique(key, return_inverse=True)
    inverse = inverse.ravel()
    count = np.bincount(inverse)
    centres = np.column_stack([np.bincount(inverse, pts[:, d]) for d in range(pts.shape[1])]) / count[:, None]
    nearest = np.full(len(count), np.inf)
    np.minimum.at(nearest, inverse, ranges)
    return inverse, centres, nearest


def _adaptive_links(
    pts: NDArray[np.float64], radius: NDArray[np.float64], k: int, radial: NDArray[np.float64] | None, stretch: float
) -> NDArray[np.int64]:
    """Pairs (i, j) among each point's ``k`` nearest that lie closer than max(radius_i, radius_j).

    With ``radial`` (unit lines of sight in the plane), the distance along a line of sight counts only
    1 / ``stretch``: the far side of an object lies behind its near side, across the gap its own shadow leaves.
    """
    k = min(k, len(pts) - 1)
    if k < 1:
        return np.zeros((0, 2), dtype=np.int64)
    reach = float(radius.max()) * (stretch if radial is not None else 1.0)
    dist, idx = cKDTree(pts).query(pts, k=k + 1, distance_upper_bound=reach)
    dist, idx = dist[:, 1:], idx[:, 1:]
    found = np.isfinite(dist)
    i = np.repeat(np.arange(len(pts)), k).reshape(-1, k)[found]
    j = idx[found]
    d = dist[found]
    if radial is not None:
        delta = pts[j, :2] - pts[i, :2]
        d = np.minimum(_stretched(delta, radial[i], stretch), _stretched(delta, radial[j], stretch))
    keep = d < np.maximum(radius[i], radius[j])
    return np.column_stack([i[keep], j[keep]])


def _stretched(delta: NDArray[np.float64], radial: NDArray[np.float64], stretch: float) -> NDArray[np.float64]:
    along = (delta * radial).sum(axis=1)
    across = delta[:, 0] * radial[:, 1] - delta[:, 1] * radial[:, 0]
    return np.hypot(along / stretch, across)


def merge_elevated(xyz: NDArray[np.float64], labels: Labels, params: ClusterParams, water_m: float = 0.0) -> Labels:
    """Join clusters that do not reach down to the water to their nearest neighbour cluster.

    A floating object always reaches the water; a cluster whose lowest point is ``elevated_m`` above it is
    a mast, funnel or superstructure seen over a gap (the rest hidden behind the hull) and joins the cluster
    nearest to it in the horizontal plane, if one lies within ``elevated_join_m``.
    """
    n_clusters = int(labels.max()) + 1 if len(labels) else 0
    if n_clusters < 2:
        return labels
    valid = labels >= 0
    zmin = np.full(n_clusters, np.inf)
    np.minimum.at(zmin, labels[valid], xyz[valid, 2])
    is_elevated = zmin > water_m + params.elevated_m
    if not is_elevated.any():
        return labels
    lifted = valid & is_elevated[np.maximum(labels, 0)]
    grounded = valid & ~lifted
    if not grounded.any():
        return labels
    dist, nearest = cKDTree(xyz[grounded, :2]).query(xyz[lifted, :2], distance_upper_bound=params.elevated_join_m)
    owner = labels[lifted]
    best = np.full(n_clusters, np.inf)
    np.minimum.at(best, owner, dist)
    closest = np.isfinite(dist) & (dist == best[owner])
    target = np.full(n_clusters, -1, dtype=np.int64)
    target[owner[closest]] = labels[grounded][nearest[closest]]
    out = labels.copy()
    moved = lifted & (target[np.maximum(labels, 0)] >= 0)
    out[moved] = target[labels[moved]]
    return relabel(out, 1)


@dataclass(frozen=True)
class Cells:
    """A cloud's occupied cells: each point's cell, cell centres, link radii and lines of sight."""

    of_point: NDArray[np.int64]
    centres: NDArray[np.float64]
    radius: NDArray[np.float64]
    radial: NDArray[np.float64] | None


def make_cells(
    xyz: NDArray[np.float64],
    sensors: NDArray[np.float64],
    radius_m: float,
    radius_per_m: float,
    *,
    planar: bool,
    stretch: float,
) -> Cells:
    """Cells a third of the local radius wide, their radii ``radius_m + radius_per_m * range`` and (planar,
    ``stretch`` > 1) their mean unit lines of sight."""
    offset = xyz[:, :2] - sensors
    ranges = np.hypot(offset[:, 0], offset[:, 1])
    pts = xyz[:, :2] if planar else xyz
    inverse, centres, nearest = _cells(pts, ranges, radius_m, radius_per_m)
    radial = None
    if planar and stretch > 1.0:
        unit = offset / np.maximum(ranges, 1e-6)[:, None]
        sums = np.column_stack([np.bincount(inverse, unit[:, 0]), np.bincount(inverse, unit[:, 1])])
        radial = sums / np.maximum(np.hypot(sums[:, 0], sums[:, 1]), 1e-9)[:, None]
    return Cells(inverse, centres, radius_m + radius_per_m * nearest, radial)


def adaptive_euclidean(
    xyz: NDArray[np.float64],
    sensors: NDArray[np.float64],
    radius_m: float,
    radius_per_m: float,
    *,
    planar: bool,
    min_points: int,
    neighbours: int = 8,
    stretch: float = 1.0,
) -> Labels:
    """Connected components of the graph linking points closer than their range-adaptive radius.

    Points first fall into cells a third of the local radius wide; two cells are linked when nearer than
    the larger of their radii ``radius_m + radius_per_m * range`` (among each cell's ``neighbours``
    nearest). ``planar`` measures distances in the horizontal plane (a hull, a cabin and a mast above it
    join); ``stretch`` > 1 (planar only) shrinks distances along each point's line of sight.
    """
    if len(xyz) == 0:
        return np.zeros(0, dtype=np.int64)
    cells = make_cells(xyz, sensors, radius_m, radius_per_m, planar=planar, stretch=stretch)
    links = _adaptive_links(cells.centres, cells.radius, neighbours, cells.radial, stretch)
    cell_labels = _components(len(cells.centres), links[:, 0], links[:, 1])
    return relabel(cell_labels[cells.of_point], min_points)


def join_views(
    xyz: list[NDArray[np.float64]],
    sensors: list[NDArray[np.float64]],
    labels: list[Labels],
    params: ClusterParams,
    water_m: float,
) -> Labels:
    """Ours on the fused cloud: each view's clusters, joined where cells of different views link.

    Equivalent to clustering the union (the same cells and criterion) for the links within a view are
    those its own clustering already made; only the links across views are searched. Elevated fragments
    are then joined as in :func:`cluster`. Returns labels for the concatenated points (noise dropped
    beforehand by the caller: every label >= 0).
    """
    offsets = np.cumsum([0] + [int(lab.max()) + 1 if len(lab) else 0 for lab in labels])
    nodes = int(offsets[-1])
    fused = (
        np.concatenate([lab + off for lab, off in zip(labels, offsets[:-1], strict=True)])
        if nodes
        else np.zeros(0, np.int64)
    )
    if nodes == 0:
        return fused
    cells = [
        make_cells(x, s, params.radius_m, params.radius_per_m, planar=True, stretch=params.radial_stretch)
        for x, s in zip(xyz, sensors, strict=True)
    ]
    cell_cluster = []
    for c, lab, off in zip(cells, labels, offsets[:-1], strict=True):
        owner = np.zeros(len(c.centres), dtype=np.int64)
        owner[c.of_point] = lab + off
        cell_cluster.append(owner)
    rows, cols = [], []
    for a in range(len(cells)):
        for b in range(a + 1, len(cells)):
            ia, ib = _cross_links(cells[a], cells[b], params)
            rows.append(cell_cluster[a][ia])
            cols.append(cell_cluster[b][ib])
    i = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    j = np.concatenate(cols) if cols else np.zeros(0, np.int64)
    joined = _components(nodes, i, j)[fused]
    return relabel(merge_elevated(np.concatenate(xyz), relabel(joined, 1), params, water_m), params.min_points)


def _cross_links(a: Cells, b: Cells, params: ClusterParams) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Cell pairs (one of ``a``, one of ``b``) closer than the larger radius, stretched along lines of sight."""
    if len(a.centres) == 0 or len(b.centres) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    k = min(params.neighbours, len(b.centres))
    stretch = params.radial_stretch
    reach = float(max(a.radius.max(), b.radius.max())) * (stretch if a.radial is not None else 1.0)
    dist, idx = cKDTree(b.centres).query(a.centres, k=k, distance_upper_bound=reach)
    dist, idx = dist.reshape(len(a.centres), k), idx.reshape(len(a.centres), k)
    found = np.isfinite(dist)
    i = np.repeat(np.arange(len(a.centres)), k).reshape(-1, k)[found]
    j = idx[found]
    d = dist[found]
    if a.radial is not None and b.radial is not None:
        delta = b.centres[j, :2] - a.centres[i, :2]
        d = np.minimum(_stretched(delta, a.radial[i], stretch), _stretched(delta, b.radial[j], stretch))
    keep = d < np.maximum(a.radius[i], b.radius[j])
    return i[keep], j[keep]


def dbscan(xyz: NDArray[np.float64], params: BaselineParams, min_points: int) -> Labels:
    """Density-based clustering (DBSCAN, open3d): core points with ``dbscan_min_points`` neighbours in eps."""
    if len(xyz) == 0:
        return np.zeros(0, dtype=np.int64)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz))
    labels = np.asarray(cloud.cluster_dbscan(params.dbscan_eps_m, params.dbscan_min_points, print_progress=False))
    return relabel(labels, min_points)


def mst_graph(xyz: NDArray[np.float64], params: BaselineParams, min_points: int) -> Labels:
    """Graph clustering: the minimum spanning tree of the k-NN graph, cut at long or inconsistent edges.

    An edge is cut when longer than ``graph_max_edge_m``, or longer than ``graph_inconsistency`` times the
    mean length of the tree edges touching its two ends (Zahn's criterion).
    """
    n = len(xyz)
    if n < 2:
        return relabel(np.zeros(n, dtype=np.int64), min_points)
    k = min(params.graph_k, n - 1)
    dist, idx = cKDTree(xyz).query(xyz, k=k + 1)
    rows = np.repeat(np.arange(n), k)
    cols = idx[:, 1:].ravel()
    w = np.maximum(dist[:, 1:].ravel(), 1e-6)
    tree = minimum_spanning_tree(coo_matrix((w, (rows, cols)), shape=(n, n)).tocsr()).tocoo()
    i, j, length = tree.row, tree.col, tree.data
    total = np.bincount(i, length, n) + np.bincount(j, length, n)
    degree = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    adjacent_sum = total[i] + total[j] - 2 * length
    adjacent_count = degree[i] + degree[j] - 2
    mean_adjacent = np.where(adjacent_count > 0, adjacent_sum / np.maximum(adjacent_count, 1), length)
    keep = (length <= params.graph_max_edge_m) & ~(
        (length > params.graph_inconsistency * mean_adjacent) & (length > 0.5 * params.graph_max_edge_m)
    )
    return relabel(_components(n, i[keep], j[keep]), min_points)


def mean_shift(xyz: NDArray[np.float64], params: BaselineParams, min_points: int) -> Labels:
    """Kernel-density clustering: horizontal mean shift with a flat kernel from binned seeds.

    Seeds start at the means of occupied cells (half a bandwidth wide), climb to the density modes, modes
    closer than half a bandwidth merge, and each point joins its nearest mode within one bandwidth.
    """
    n = len(xyz)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    xy = xyz[:, :2]
    bw = params.meanshift_bandwidth_m
    cells = np.floor(xy / (bw / 2)).astype(np.int64)
    _, inverse = np.unique(cells, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    counts = np.bincount(inverse)
    seeds = np.column_stack([np.bincount(inverse, xy[:, 0]), np.bincount(inverse, xy[:, 1])]) / counts[:, None]
    tree = cKDTree(xy)
    for _ in range(params.meanshift_iterations):
        members = tree.query_ball_point(seeds, bw, return_sorted=False)
        sizes = np.array([len(m) for m in members])
        flat = np.fromiter((p for m in members for p in m), dtype=np.int64, count=int(sizes.sum()))
        owner = np.repeat(np.arange(len(seeds)), sizes)
        sums = np.column_stack(
            [np.bincount(owner, xy[flat, 0], len(seeds)), np.bincount(owner, xy[flat, 1], len(seeds))]
        )
        new = np.where(sizes[:, None] > 0, sums / np.maximum(sizes, 1)[:, None], seeds)
        moved = float(np.abs(new - seeds).max())
        seeds = new
        if moved < 1e-3 * bw:
            break
    order = np.argsort(-counts)
    modes: list[NDArray[np.float64]] = []
    for s in seeds[order]:
        if not modes or np.min(np.linalg.norm(np.asarray(modes) - s, axis=1)) >= bw / 2:
            modes.append(s)
    dist, nearest = cKDTree(np.asarray(modes)).query(xy)
    return relabel(np.where(dist <= bw, nearest, -1), min_points)


def cluster(
    method: ClusterMethod,
    xyz: NDArray[np.float64],
    sensors: NDArray[np.float64],
    params: ClusterParams,
    water_m: float = 0.0,
    baselines: BaselineParams | None = None,
) -> Labels:
    """Cluster ``xyz`` (local frame) with ``method``; ``sensors`` (N, 2) is where each point's LiDAR was.

    Ours (``bev``) also joins elevated fragments to their nearest cluster (:func:`merge_elevated`) using the
    height ``water_m`` the sea filter kept points above. The baselines take ``baselines`` (defaults if None).
    """
    base = baselines if baselines is not None else BaselineParams()
    match method:
        case ClusterMethod.BEV:
            labels = adaptive_euclidean(
                xyz,
                sensors,
                params.radius_m,
                params.radius_per_m,
                planar=True,
                min_points=params.min_points,
                neighbours=params.neighbours,
                stretch=params.radial_stretch,
            )
            return relabel(merge_elevated(xyz, labels, params, water_m), params.min_points)
        case ClusterMethod.EUCLIDEAN:
            return adaptive_euclidean(
                xyz, sensors, base.euclid_radius_m, base.euclid_radius_per_m, planar=False, min_points=params.min_points
            )
        case ClusterMethod.DBSCAN:
            return dbscan(xyz, base, params.min_points)
        case ClusterMethod.GRAPH:
            return mst_graph(xyz, base, params.min_points)
        case ClusterMethod.MEANSHIFT:
            return mean_shift(xyz, base, params.min_points)
    raise ValueError(f"unknown clustering method {method!r}")
