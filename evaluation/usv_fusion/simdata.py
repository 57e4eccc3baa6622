"""Simulated harbour pairs as the fusion sees them: wire scans (header + points) and the ground truth.

This is the fusion's only link to ``services.sim.harbour`` (evaluation, training data and the benchmark); the
service itself never imports the simulator.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

import numpy as np
from numpy.typing import NDArray

from services.sim.harbour import HarbourConfig, ObjectTruth, ScanPair, generate_pair
from services.sim.harbour.asset import scan_message
from services.sim.harbour.labels import FIRST_OBSTACLE_ID, ObjectKind
from services.usv_fusion.frames import LocalFrame
from services.usv_fusion.scan import View

logger = logging.getLogger(__name__)

EPOCH = datetime(2024, 1, 1, tzinfo=UTC)


@dataclass(frozen=True)
class SimPair:
    """A simulated pair: the two wire views, per-point labels, ground truth and the harbour's frame."""

    seed: int
    sea_state: str
    views: tuple[View, View]
    labels: tuple[NDArray[np.int32], NDArray[np.int32]]
    usv_ids: tuple[int, int]
    objects: tuple[ObjectTruth, ...]
    frame: LocalFrame
    true_sensor_to_local: tuple[NDArray[np.float64], NDArray[np.float64]]
    """Each scan's sensor-to-``frame`` transform under the true pose (4x4)."""

    @property
    def obstacles(self) -> tuple[ObjectTruth, ...]:
        """Ground truth of the obstacles (not the USVs)."""
        return tuple(o for o in self.objects if o.object_id >= FIRST_OBSTACLE_ID)

    @property
    def usvs(self) -> tuple[ObjectTruth, ...]:
        """Ground truth of the two USVs."""
        return tuple(o for o in self.objects if o.kind == ObjectKind.USV)


def views_of(pair: ScanPair, *, sensor: str = "lidar") -> SimPair:
    """Turn a simulator pair into wire views (reported poses only) with the labels kept aside."""
    capture = EPOCH + timedelta(seconds=pair.t_s)
    views = []
    labels = []
    for k, scan in enumerate(pair.scans):
        header, points = scan_message(scan, asset=scan.usv, sensor=sensor, seq=pair.index * 2 + k, capture_time=capture)
        views.append(View(header=header, points=points))
        cloud_labels = scan.cloud.labels
        labels.append(
            cloud_labels.astype(np.int32) if cloud_labels is not None else np.zeros(len(points), dtype=np.int32)
        )
    lat, lon, alt = pair.origin_wgs84
    return SimPair(
        seed=pair.seed,
        sea_state=pair.sea_state,
        views=(views[0], views[1]),
        labels=(labels[0], labels[1]),
        usv_ids=(pair.scans[0].usv_id, pair.scans[1].usv_id),
        objects=pair.objects,
        frame=LocalFrame(lat, lon, alt),
        true_sensor_to_local=(pair.scans[0].sensor_to_enu(), pair.scans[1].sensor_to_enu()),
    )


def simulate(
    seed: int,
    sea_state: str = "calm",
    n_obstacles: int = 12,
    *,
    lidar: str = "hdl32",
    kind_weights: tuple[float, float, float] = (0.4, 0.4, 0.2),
    config: HarbourConfig | None = None,
) -> SimPair:
    """Generate one seeded harbour pair and return it as wire views with ground truth."""
    pair = generate_pair(seed, sea_state, n_obstacles, lidar=lidar, kind_weights=kind_weights, config=config)
    return views_of(pair)
