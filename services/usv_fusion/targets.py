"""Suspected targets of one view: preprocessing, clustering, MGNN-DANet classification and the partner search."""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from services.usv_fusion.clustering import cluster
from services.usv_fusion.config import ClusterMethod, PipelineConfig
from services.usv_fusion.features import OBSTACLE, PARTNER, TargetInputs, target_inputs
from services.usv_fusion.frames import Placement
from services.usv_fusion.matcher import Classification
from services.usv_fusion.preprocess import Filtered, check_points, preprocess

logger = logging.getLogger(__name__)


class Matcher(Protocol):
    """What the pipeline needs of the network."""

    def classify(self, inputs: TargetInputs) -> Classification: ...


@dataclass(frozen=True)
class ViewTargets:
    """One view's suspected targets and what the network made of them."""

    usv: str
    placement: Placement
    filtered: Filtered
    labels: NDArray[np.int64]
    """Cluster of each filtered point (-1: noise)."""
    sizes: NDArray[np.int64]
    centres: NDArray[np.float64]
    """(K, 3) mean of each cluster's points (local frame)."""
    classification: Classification
    partner: int | None = None
    """The cluster matched to the partner USV, if any."""
    partner_xy: NDArray[np.float64] | None = None
    """Where the partner's hull reference point is seen (local frame, m)."""

    @property
    def n_clusters(self) -> int:
        """Number of suspected targets."""
        return len(self.sizes)

    @property
    def floating(self) -> NDArray[np.float32]:
        """(K,) probability that each target floats on the water (partner or obstacle, not land or clutter)."""
        probs = self.classification.probs
        return probs[:, PARTNER] + probs[:, OBSTACLE]


@dataclass(frozen=True)
class Segments:
    """One view's points above the sea, their clusters and the network inputs of the clusters."""

    filtered: Filtered
    labels: NDArray[np.int64]
    sizes: NDArray[np.int64]
    centres: NDArray[np.float64]
    inputs: TargetInputs


def segment(points: NDArray[np.floating], placement: Placement, config: PipelineConfig) -> Segments:
    """Preprocess one scan and cluster it into suspected targets; raises ``CorruptScan``."""
    pts = check_points(points)
    filtered = preprocess(pts, placement, config.hull, config.sea)
    sensors = np.broadcast_to(filtered.sensor_xy, (len(filtered.xyz), 2))
    labels = cluster(ClusterMethod.BEV, filtered.xyz, sensors, config.clustering, filtered.water_threshold_m)
    n = int(labels.max()) + 1 if len(labels) else 0
    valid = labels >= 0
    sizes = np.bincount(labels[valid], minlength=n).astype(np.int64)
    centres = np.zeros((n, 3))
    if n:
        for d in range(3):
            centres[:, d] = np.bincount(labels[valid], filtered.xyz[valid, d], n) / sizes
    inputs = target_inputs(filtered.xyz, filtered.intensity, labels, n, filtered.sensor_xy)
    return Segments(filtered, labels, sizes, centres, inputs)


def find_targets(
    usv: str, points: NDArray[np.floating], placement: Placement, config: PipelineConfig, matcher: Matcher
) -> ViewTargets:
    """Segment one scan into suspected targets and classify them; raises ``CorruptScan``."""
    seg = segment(points, placement, config)
    return ViewTargets(
        usv=usv,
        placement=placement,
        filtered=seg.filtered,
        labels=seg.labels,
        sizes=seg.sizes,
        centres=seg.centres,
        classification=matcher.classify(seg.inputs),
    )


def partner_gate(targets: ViewTargets, predicted_xy: NDArray[np.float64], config: PipelineConfig) -> NDArray[np.bool_]:
    """Targets close enough to where the partner's GNSS puts it."""
    params = config.matching
    distance = float(np.hypot(*(predicted_xy[:2] - targets.placement.sensor_xy)))
    radius = params.gate_m + params.gate_per_m * distance
    return np.hypot(*(targets.centres[:, :2] - predicted_xy[:2]).T) <= radius


def find_partner(targets: ViewTargets, predicted_xy: NDArray[np.float64], config: PipelineConfig) -> ViewTargets:
    """Match the partner: the best-scoring target within the GNSS gate, if its score is high enough.

    The partner's hull reference point is the matched cluster's centre pushed ``centre_bias_m`` away from the
    observer (a LiDAR sees only the near side of a hull).
    """
    if targets.n_clusters == 0:
        return targets
    score = np.where(partner_gate(targets, predicted_xy, config), targets.classification.probs[:, PARTNER], -1.0)
    best = int(np.argmax(score))
    if score[best] < config.matching.min_score:
        return targets
    centre = targets.centres[best, :2]
    los = centre - targets.placement.sensor_xy
    los = los / max(float(np.hypot(*los)), 1e-6)
    return replace(targets, partner=best, partner_xy=centre + config.matching.centre_bias_m * los)
