"""The fusion pipeline: two USV views -> suspected targets -> partner match -> pose correction -> obstacles."""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from services.usv_fusion.boxes import Box, fit_box
from services.usv_fusion.clustering import cluster, join_views, relabel
from services.usv_fusion.config import ClusterMethod, FusionMode, PipelineConfig
from services.usv_fusion.features import CLUTTER
from services.usv_fusion.frames import FloatArray, LocalFrame, place, transform
from services.usv_fusion.registration import (
    IDENTITY,
    Correction,
    fpfh_ransac,
    partner_correction,
    refine_icp,
    split_frames,
)
from services.usv_fusion.scan import View
from services.usv_fusion.targets import Matcher, ViewTargets, find_partner, find_targets

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class FusedObstacle:
    """One obstacle found in the fused cloud (local frame)."""

    box: Box
    seen_by: tuple[str, ...]
    confidence: float
    n_points: int
    points_by_usv: dict[str, int]


@dataclass(frozen=True)
class FusionResult:
    """What the pipeline found in one pair of scans, with the intermediate results for evaluation."""

    frame: LocalFrame
    usvs: tuple[str, ...]
    detections: list[FusedObstacle]
    targets: tuple[ViewTargets, ...]
    view_transforms: tuple[FloatArray, ...]
    """Per used view: local-frame placement -> common frame (4x4)."""
    correction: Correction
    timings_ms: dict[str, float] = field(default_factory=dict)


def _single(mode: FusionMode) -> int | None:
    return {FusionMode.SINGLE_A: 0, FusionMode.SINGLE_B: 1}.get(mode)


class FusionPipeline:
    """MGNN-DANet collaborative detection, and its baselines by configuration (mode, clustering method)."""

    def __init__(self, config: PipelineConfig, matcher: Matcher) -> None:
        self.config = config
        self.matcher = matcher

    def run(self, views: Sequence[View], frame: LocalFrame | None = None) -> FusionResult:
        """Fuse a pair of views (scans at the same instant); raises ``CorruptScan`` for an unusable scan."""
        if len(views) != 2:
            raise ValueError("the fusion takes a pair of views")
        config = self.config
        timings: dict[str, float] = {}
        start = time.perf_counter()
        frame = frame if frame is not None else LocalFrame.between([v.header.pose for v in views])
        placements = [place(v.header.pose, v.header.sensor_height_m, frame) for v in views]
        single = _single(config.mode)
        used = [single] if single is not None else [0, 1]
        targets: list[ViewTargets] = []
        for k in used:
            found = find_targets(views[k].usv, views[k].points, placements[k], config, self.matcher)
            targets.append(find_partner(found, placements[1 - k].position, config))
        timings["targets"] = _ms(start)
        mark = time.perf_counter()
        correction = IDENTITY
        transforms: tuple[FloatArray, ...]
        if single is None:
            correction = self._correction(targets[0], targets[1])
            transforms = split_frames(correction.matrix)
        else:
            transforms = (np.eye(4),)
        timings["registration"] = _ms(mark)
        mark = time.perf_counter()
        to_common = transforms if single is None else (np.eye(4), np.eye(4))
        fleet = np.array([(m @ np.append(p.position, 1.0))[:2] for p, m in zip(placements, to_common, strict=True)])
        detections = self._detect(targets, transforms, fleet)
        timings["detection"] = _ms(mark)
        timings["total"] = _ms(start)
        return FusionResult(
            frame=frame,
            usvs=tuple(t.usv for t in targets),
            detections=detections,
            targets=tuple(targets),
            view_transforms=tuple(transforms),
            correction=correction,
            timings_ms=timings,
        )

    def _correction(self, ta: ViewTargets, tb: ViewTargets) -> Correction:
        params = self.config.registration
        mode = self.config.mode
        about = tb.placement.sensor_to_local[:3, 3]
        if mode == FusionMode.GNSS:
            return IDENTITY
        if mode == FusionMode.FPFH_RANSAC:
            matrix = fpfh_ransac(_object_points(tb), _object_points(ta), about, params)
            return IDENTITY if matrix is None else Correction(matrix, "fpfh_ransac")
        if mode == FusionMode.GNSS_ICP:
            correction = IDENTITY
        else:
            correction = partner_correction(ta.partner_xy, tb.partner_xy, ta.placement, tb.placement)
        if not params.icp:
            return correction
        moved = correction.matrix @ np.append(about, 1.0)
        refined = refine_icp(transform(_object_points(tb), correction.matrix), _object_points(ta), moved[:3], params)
        if refined is None:
            return correction
        return Correction(refined @ correction.matrix, correction.source, icp=True)

    def _detect(
        self, targets: list[ViewTargets], transforms: Sequence[FloatArray], fleet: NDArray[np.float64]
    ) -> list[FusedObstacle]:
        """Fused clusters -> obstacles; ``fleet`` (2, 2) are both USVs' positions in the common frame."""
        config = self.config
        xyz_parts, view_parts, float_parts, sensor_parts, label_parts = [], [], [], [], []
        for v, (t, matrix) in enumerate(zip(targets, transforms, strict=True)):
            keep = t.labels >= 0
            if t.partner is not None:
                keep &= t.labels != t.partner
            xyz_parts.append(transform(t.filtered.xyz[keep], matrix))
            view_parts.append(np.full(int(keep.sum()), v, dtype=np.int64))
            float_parts.append(t.floating[t.labels[keep]])
            sensor = matrix[:2, :2] @ t.placement.sensor_xy + matrix[:2, 3]
            sensor_parts.append(np.broadcast_to(sensor, (int(keep.sum()), 2)))
            label_parts.append(relabel(t.labels[keep], 1))
        xyz = np.concatenate(xyz_parts)
        if len(xyz) == 0:
            return []
        view = np.concatenate(view_parts)
        floating = np.concatenate(float_parts).astype(np.float64)
        water = max(t.filtered.water_threshold_m for t in targets)
        if config.cluster == ClusterMethod.BEV:
            labels = join_views(xyz_parts, sensor_parts, label_parts, config.clustering, water)
        else:
            labels = cluster(
                config.cluster, xyz, np.concatenate(sensor_parts), config.clustering, water, config.baselines
            )
        n = int(labels.max()) + 1
        if n == 0:
            return []
        valid = labels >= 0
        nv = len(targets)
        key = labels[valid] * nv + view[valid]
        counts = np.bincount(key, minlength=n * nv).reshape(n, nv)
        sums = np.bincount(key, floating[valid], minlength=n * nv).reshape(n, nv)
        per_view = np.where(counts > 0, sums / np.maximum(counts, 1), 0.0)
        confidence = per_view.max(axis=1)
        sizes = counts.sum(axis=1)
        det = config.detection
        order = np.argsort(labels, kind="stable")
        bounds = np.searchsorted(labels[order], np.arange(n + 1))
        out: list[FusedObstacle] = []
        for k in range(n):
            if sizes[k] < det.min_points or confidence[k] < det.min_obstacle_prob:
                continue
            box = fit_box(xyz[order[bounds[k] : bounds[k + 1]]], water)
            if box.length > det.max_size_m or np.hypot(*(fleet - box.centre[:2]).T).min() < det.usv_clearance_m:
                continue
            by_usv = {targets[v].usv: int(counts[k, v]) for v in range(nv) if counts[k, v] > 0}
            seen = tuple(u for u, c in by_usv.items() if c >= det.seen_by_min_points) or (
                max(by_usv, key=by_usv.__getitem__),
            )
            out.append(FusedObstacle(box, seen, float(confidence[k]), int(sizes[k]), by_usv))
        return out


def _object_points(t: ViewTargets) -> NDArray[np.float64]:
    """A view's points on things (not clutter, not the partner), for registration."""
    keep = t.labels >= 0
    if t.n_clusters:
        solid = t.classification.probs[:, CLUTTER] < 0.5
        keep &= solid[np.maximum(t.labels, 0)]
    if t.partner is not None:
        keep &= t.labels != t.partner
    return t.filtered.xyz[keep]


def _ms(since: float) -> float:
    return (time.perf_counter() - since) * 1000.0
