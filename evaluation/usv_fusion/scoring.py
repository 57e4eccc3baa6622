"""Scoring against the simulator's ground truth: detections to obstacles, matching by point-count bin, pose error.

Definitions (also in docs/usv_fusion.md):

- A ground-truth obstacle is *detectable* when at least one USV's scan holds ``min_points`` (5) of its points.
- A detection *matches* an obstacle when its centre lies inside the obstacle's box grown by ``margin_m``
  (1 m) on every side, in the horizontal plane of the common frame. Pairs are assigned one to one, nearest
  centres first.
- Miss-detection rate = detectable obstacles without a detection / detectable obstacles.
- False-alarm rate = detections that match no obstacle / detections, where a detection matched to an
  obstacle that is not detectable counts in neither (it is a real object, but not in the reference set).
  Detections of a USV, of land, of sea clutter, and second detections of one obstacle are false alarms.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from evaluation.usv_fusion.simdata import SimPair
from services.sim.harbour import ObjectTruth, point_bin
from services.sim.harbour.labels import FIRST_OBSTACLE_ID, WATER
from services.sim.harbour.labels import LAND as LAND_LABEL
from services.usv_fusion.features import CLUTTER, LAND, OBSTACLE, PARTNER
from services.usv_fusion.frames import FloatArray, transform
from services.usv_fusion.pipeline import FusedObstacle, FusionResult
from services.usv_fusion.targets import ViewTargets

logger = logging.getLogger(__name__)

MIN_POINTS = 5
MARGIN_M = 1.0


def box_distance(xy: NDArray[np.float64], obj: ObjectTruth) -> float:
    """Horizontal distance from ``xy`` to the obstacle's box (0 inside)."""
    yaw = math.radians(90.0 - obj.heading_deg)
    c, s = math.cos(yaw), math.sin(yaw)
    rel = xy[:2] - np.asarray(obj.center_enu[:2])
    local = np.array([c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]])
    outside = np.maximum(np.abs(local) - np.asarray(obj.size[:2]) / 2, 0.0)
    return float(np.hypot(*outside))


@dataclass
class DetectionCounts:
    """Counts behind the miss-detection and false-alarm rates."""

    detectable: int = 0
    hits: int = 0
    detections: int = 0
    false_alarms: int = 0
    ignored: int = 0
    kinds: dict[str, int] = field(default_factory=dict)
    """False alarms by what they hit: usv, duplicate, other (land, clutter)."""

    def add(self, other: DetectionCounts) -> None:
        """Accumulate ``other`` into this."""
        self.detectable += other.detectable
        self.hits += other.hits
        self.detections += other.detections
        self.false_alarms += other.false_alarms
        self.ignored += other.ignored
        for k, v in other.kinds.items():
            self.kinds[k] = self.kinds.get(k, 0) + v

    @property
    def miss_detection_rate(self) -> float:
        """Detectable obstacles missed / detectable obstacles."""
        return (self.detectable - self.hits) / self.detectable if self.detectable else float("nan")

    @property
    def false_alarm_rate(self) -> float:
        """Unmatched detections / detections (ignored ones left out)."""
        counted = self.detections - self.ignored
        return self.false_alarms / counted if counted else 0.0


def detectable(obj: ObjectTruth, min_points: int = MIN_POINTS) -> bool:
    """Whether at least one USV saw ``min_points`` of the obstacle's points."""
    return max(obj.points.values(), default=0) >= min_points


def score_detections(
    detections: list[FusedObstacle], sim: SimPair, *, min_points: int = MIN_POINTS, margin_m: float = MARGIN_M
) -> DetectionCounts:
    """Match detections (common frame = the harbour's ENU frame) to the pair's obstacles."""
    obstacles = sim.obstacles
    candidates = []
    for d, det in enumerate(detections):
        centre = det.box.centre
        for g, obj in enumerate(obstacles):
            if box_distance(centre, obj) <= margin_m:
                candidates.append((float(np.hypot(*(centre[:2] - np.asarray(obj.center_enu[:2])))), d, g))
    candidates.sort()
    det_to_gt: dict[int, int] = {}
    gt_taken: set[int] = set()
    for _, d, g in candidates:
        if d in det_to_gt or g in gt_taken:
            continue
        det_to_gt[d] = g
        gt_taken.add(g)
    counts = DetectionCounts()
    is_detectable = [detectable(o, min_points) for o in obstacles]
    counts.detectable = sum(is_detectable)
    counts.hits = sum(1 for g in gt_taken if is_detectable[g])
    counts.detections = len(detections)
    for d, det in enumerate(detections):
        if d in det_to_gt:
            if not is_detectable[det_to_gt[d]]:
                counts.ignored += 1
            continue
        counts.false_alarms += 1
        kind = _false_alarm_kind(det.box.centre, sim, gt_taken, margin_m)
        counts.kinds[kind] = counts.kinds.get(kind, 0) + 1
    return counts


def _false_alarm_kind(centre: FloatArray, sim: SimPair, taken: set[int], margin_m: float) -> str:
    if any(box_distance(centre, u) <= margin_m for u in sim.usvs):
        return "usv"
    if any(box_distance(centre, sim.obstacles[g]) <= margin_m for g in taken):
        return "duplicate"
    return "other"


@dataclass
class MatchCounts:
    """Partner-matching counts of one point-count bin."""

    targets: int = 0
    partners: int = 0
    true_pos: int = 0
    false_pos: int = 0
    correct: int = 0

    def add(self, other: MatchCounts) -> None:
        """Accumulate ``other`` into this."""
        self.targets += other.targets
        self.partners += other.partners
        self.true_pos += other.true_pos
        self.false_pos += other.false_pos
        self.correct += other.correct

    @property
    def precision(self) -> float:
        """Targets matched to the partner that are the partner / targets matched to the partner."""
        called = self.true_pos + self.false_pos
        return self.true_pos / called if called else float("nan")

    @property
    def accuracy(self) -> float:
        """Targets whose partner / not-partner decision is right / targets."""
        return self.correct / self.targets if self.targets else float("nan")

    @property
    def recall(self) -> float:
        """Partner targets matched / partner targets."""
        return self.true_pos / self.partners if self.partners else float("nan")


def target_classes(
    labels: NDArray[np.int64], point_labels: NDArray[np.int32], n: int, own_id: int, partner_id: int
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float32]]:
    """Class, majority simulator label and purity of each of ``n`` clusters."""
    classes = np.full(n, CLUTTER, dtype=np.int64)
    majority = np.zeros(n, dtype=np.int64)
    purity = np.zeros(n, dtype=np.float32)
    for k in range(n):
        ids, counts = np.unique(point_labels[labels == k], return_counts=True)
        top = int(ids[np.argmax(counts)])
        majority[k] = top
        purity[k] = counts.max() / counts.sum()
        if top == partner_id:
            classes[k] = PARTNER
        elif top >= FIRST_OBSTACLE_ID:
            classes[k] = OBSTACLE
        elif top == LAND_LABEL:
            classes[k] = LAND
        elif top in (WATER, own_id):
            classes[k] = CLUTTER
    return classes, majority, purity


def target_truth(t: ViewTargets, labels: NDArray[np.int32], partner_id: int) -> NDArray[np.bool_]:
    """Which of a view's targets are the partner USV (majority of its points)."""
    point_labels = labels[t.filtered.index]
    out = np.zeros(t.n_clusters, dtype=bool)
    for k in range(t.n_clusters):
        ids, counts = np.unique(point_labels[t.labels == k], return_counts=True)
        out[k] = int(ids[np.argmax(counts)]) == partner_id
    return out


def score_matching(
    t: ViewTargets, is_partner: NDArray[np.bool_], *, gated: bool, threshold: float = 0.5
) -> dict[str, MatchCounts]:
    """Partner-matching counts by point-count bin: the network alone (score >= threshold), or the gated pick."""
    if gated:
        called = np.zeros(t.n_clusters, dtype=bool)
        if t.partner is not None:
            called[t.partner] = True
    else:
        called = t.classification.probs[:, PARTNER] >= threshold
    out: dict[str, MatchCounts] = {}
    for k in range(t.n_clusters):
        counts = out.setdefault(point_bin(int(t.sizes[k])), MatchCounts())
        counts.targets += 1
        counts.partners += int(is_partner[k])
        counts.true_pos += int(called[k] and is_partner[k])
        counts.false_pos += int(called[k] and not is_partner[k])
        counts.correct += int(called[k] == is_partner[k])
    return out


def misalignment(result: FusionResult, sim: SimPair) -> float:
    """RMS horizontal distance (m) between where the fused cloud puts view B's obstacle points and where
    view A's frame would put the same points: how well the two views are registered to each other."""
    labels = sim.labels[1]
    keep = labels >= 10
    if keep.sum() < 10 or len(result.view_transforms) != 2:
        return float("nan")
    true_sensor_to_local = sim.true_sensor_to_local
    pts = sim.views[1].points[keep, :3]
    est_a = result.view_transforms[0] @ result.targets[0].placement.sensor_to_local
    est_b = result.view_transforms[1] @ result.targets[1].placement.sensor_to_local
    truth_xyz = transform(pts, true_sensor_to_local[1])
    to_sensor_a = np.asarray(np.linalg.inv(true_sensor_to_local[0]), dtype=np.float64)
    in_a = transform(transform(truth_xyz, to_sensor_a), est_a)
    diff = (transform(pts, est_b) - in_a)[:, :2]
    return float(np.sqrt((diff**2).sum(axis=1).mean()))
