"""Network input of a suspected target: a fixed count of points (virtual point sampling) in a canonical frame.

The canonical frame puts the cluster's horizontal centroid at the origin with x along the line of sight
(from the sensor to the centroid), z the height above the water, metres divided by :data:`SCALE_M`. Sparse
clusters are filled up to :data:`N_POINTS` with virtual points drawn on segments between a point and one of
its nearest neighbours in the cluster; dense ones are subsampled at random. The draws are seeded, so the
same view always gives the same inputs.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

logger = logging.getLogger(__name__)

N_POINTS = 48
"""Points per target fed to the network."""
SCALE_M = 4.0
"""Metres per unit of the network's coordinates."""
CONTEXT = 8
"""Per-target context features (see :func:`context_features`)."""
CLASSES = ("partner", "obstacle", "land", "clutter")
"""What the network tells apart: the partner USV, an obstacle on the water, land, sea clutter or own hull."""
PARTNER, OBSTACLE, LAND, CLUTTER = range(4)
_NEIGHBOURS = 4


@dataclass(frozen=True)
class TargetInputs:
    """Inputs of a batch of targets: (B, N_POINTS, 4) points and (B, CONTEXT) context."""

    points: NDArray[np.float32]
    context: NDArray[np.float32]

    def __len__(self) -> int:
        return int(self.points.shape[0])


def _segments(
    labels: NDArray[np.int64], n_clusters: int
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Point rows grouped by cluster (noise left out), each row's cluster, and each cluster's first row."""
    rows = np.flatnonzero(labels >= 0)
    rows = rows[np.argsort(labels[rows], kind="stable")]
    owner = labels[rows]
    counts = np.bincount(owner, minlength=n_clusters)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    return rows, owner, starts


def target_inputs(
    xyz: NDArray[np.float64],
    intensity: NDArray[np.float32],
    labels: NDArray[np.int64],
    n_clusters: int,
    sensor_xy: NDArray[np.float64],
) -> TargetInputs:
    """Network inputs of clusters 0..n_clusters-1 of one view (``labels`` per point, -1 noise), all at once.

    Context per target: range / 100, log(1 + n) / log(2001), horizontal extents along and across its main
    axis / 20, top height / 10, lowest height / 5, height span / 10, mean intensity.
    """
    points = np.zeros((n_clusters, N_POINTS, 4), dtype=np.float32)
    context = np.zeros((n_clusters, CONTEXT), dtype=np.float32)
    if n_clusters == 0:
        return TargetInputs(points, context)
    rows, owner, starts = _segments(labels, n_clusters)
    counts = np.bincount(owner, minlength=n_clusters).astype(np.float64)
    p = xyz[rows]
    inten = intensity[rows].astype(np.float64)
    centre = np.column_stack([np.bincount(owner, p[:, 0]), np.bincount(owner, p[:, 1])]) / counts[:, None]
    los = centre - sensor_xy
    angle = np.arctan2(los[:, 1], los[:, 0])
    c, s = np.cos(angle)[owner], np.sin(angle)[owner]
    rel = p[:, :2] - centre[owner]
    u = c * rel[:, 0] + s * rel[:, 1]
    v = -s * rel[:, 0] + c * rel[:, 1]
    z = p[:, 2]
    suu, suv, svv = (np.bincount(owner, w) / counts for w in (u * u, u * v, v * v))
    theta = 0.5 * np.arctan2(2 * suv, suu - svv)
    ct, st = np.cos(theta)[owner], np.sin(theta)[owner]
    major = ct * u + st * v
    minor = -st * u + ct * v
    span1 = np.maximum.reduceat(major, starts) - np.minimum.reduceat(major, starts)
    span2 = np.maximum.reduceat(minor, starts) - np.minimum.reduceat(minor, starts)
    ztop, zlow = np.maximum.reduceat(z, starts), np.minimum.reduceat(z, starts)
    context[:] = np.column_stack(
        [
            np.hypot(los[:, 0], los[:, 1]) / 100.0,
            np.log1p(counts) / math.log1p(2000.0),
            np.maximum(span1, span2) / 20.0,
            np.minimum(span1, span2) / 20.0,
            ztop / 10.0,
            zlow / 5.0,
            (ztop - zlow) / 10.0,
            np.bincount(owner, inten) / counts,
        ]
    )
    feats = np.column_stack([u / SCALE_M, v / SCALE_M, z / SCALE_M, inten])
    rng = np.random.default_rng(0)
    shuffled = np.lexsort((rng.random(len(rows)), owner))
    rank = np.arange(len(rows)) - starts[owner[shuffled]]
    take = rank < N_POINTS
    points[owner[shuffled][take], rank[take]] = feats[shuffled][take]
    _virtual_points(points, feats, p, owner, starts, counts.astype(np.int64), rng)
    return TargetInputs(points, context)


def _virtual_points(
    points: NDArray[np.float32],
    feats: NDArray[np.float64],
    xyz: NDArray[np.float64],
    owner: NDArray[np.int64],
    starts: NDArray[np.int64],
    counts: NDArray[np.int64],
    rng: np.random.Generator,
) -> None:
    """Fill sparse clusters up to N_POINTS with points on segments from a point to one of its nearest neighbours."""
    sparse = np.flatnonzero(counts < N_POINTS)
    if len(sparse) == 0:
        return
    need = N_POINTS - counts[sparse]
    cluster = np.repeat(sparse, need)
    slot = np.arange(int(need.sum())) - np.repeat(np.cumsum(need) - need, need) + counts[cluster]
    src = starts[cluster] + (rng.random(len(cluster)) * counts[cluster]).astype(np.int64)
    members = np.flatnonzero(np.isin(owner, sparse))
    k = min(_NEIGHBOURS + 1, len(members))
    _, near = cKDTree(xyz[members]).query(xyz[members], k=k)
    near = members[np.asarray(near).reshape(len(members), k)]
    lookup = np.full(len(owner), -1, dtype=np.int64)
    lookup[members] = np.arange(len(members))
    candidates = near[lookup[src]]
    same = owner[candidates] == owner[src][:, None]
    same[:, 0] = False
    pick = rng.random((len(src), k)) * same
    dst = np.where(same.any(axis=1), candidates[np.arange(len(src)), np.argmax(pick, axis=1)], src)
    t = rng.random(len(src))[:, None]
    points[cluster, slot] = feats[src] + t * (feats[dst] - feats[src])
