"""Detection quality: IoU matching, completeness CM, correctness CR, quality Q, and VOC-style AP@0.5 per class.

Definitions (docs/detection.md): per image and class, detections (best score first) are matched greedily to
the unmatched ground-truth box of the same class with the highest IoU, if that IoU is at least 0.5 (TP); the
rest are false positives (FP) unless they lie in an ignore region (IoU or the share of the detection inside
it at least 0.5), where they are not counted; unmatched ground truth is FN.
CM = TP / (TP + FN), CR = TP / (TP + FP), Q = TP / (TP + FP + FN); AP is the area under the precision-recall
curve with all-point interpolation (VOC 2010+), mAP50 the mean AP over classes with ground truth.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm import tqdm

from evaluation import plots
from evaluation.detection.datasets import Format, GtBox, Sample, load_dataset
from services.detection.classes import PLATFORM_CLASSES, ClassMap
from services.detection.detector import Detector, RawDetection
from services.detection.nms import pairwise_iou
from services.detection.registry import build_detector, default_detector_name
from services.detection.slicing import SlicedDetector, SlicingConfig

logger = logging.getLogger(__name__)


@dataclass
class ClassTally:
    """Every counted detection of one class (score, TP or not) and the number of ground-truth objects."""

    scores: list[float] = field(default_factory=list)
    hits: list[bool] = field(default_factory=list)
    gt: int = 0

    def sorted(self) -> tuple[np.ndarray, np.ndarray]:
        """(scores, hits) best score first."""
        scores = np.asarray(self.scores, np.float64)
        order = np.argsort(-scores, kind="stable")
        return scores[order], np.asarray(self.hits, bool)[order]


def _boxes(items: Sequence[GtBox | RawDetection]) -> np.ndarray:
    return np.array([[b.x1, b.y1, b.x2, b.y2] for b in items], np.float64).reshape(-1, 4)


def in_ignore_region(dets: np.ndarray, ignores: np.ndarray, threshold: float) -> np.ndarray:
    """For each detection box, whether its IoU with an ignore region, or the share of it inside one, reaches
    ``threshold``."""
    if len(dets) == 0 or len(ignores) == 0:
        return np.zeros(len(dets), bool)
    iou = pairwise_iou(dets, ignores)
    ix = np.clip(
        np.minimum(dets[:, None, 2], ignores[None, :, 2]) - np.maximum(dets[:, None, 0], ignores[None, :, 0]), 0, None
    )
    iy = np.clip(
        np.minimum(dets[:, None, 3], ignores[None, :, 3]) - np.maximum(dets[:, None, 1], ignores[None, :, 1]), 0, None
    )
    area = np.maximum((dets[:, 2] - dets[:, 0]) * (dets[:, 3] - dets[:, 1]), 1e-12)
    inside = ix * iy / area[:, None]
    return (np.maximum(iou, inside) >= threshold).any(axis=1)


def match_image(
    detections: Sequence[RawDetection],
    sample: Sample,
    classes: Sequence[str],
    tallies: dict[str, ClassTally],
    iou_threshold: float = 0.5,
    label_map: ClassMap | None = None,
) -> None:
    """Match one image's detections to its ground truth and add the outcome to ``tallies``.

    Detection labels are mapped to platform classes with ``label_map`` (default aliases); others are dropped.
    """
    mapper = label_map or ClassMap()
    ignores = _boxes(sample.ignores)
    for cls in classes:
        gt = [b for b in sample.objects if b.label == cls]
        dets = sorted((d for d in detections if mapper(d.label) == cls), key=lambda d: -d.score)
        tally = tallies.setdefault(cls, ClassTally())
        tally.gt += len(gt)
        iou = pairwise_iou(_boxes(dets), _boxes(gt))
        taken = np.zeros(len(gt), bool)
        hits = np.zeros(len(dets), bool)
        for i in range(len(dets)):
            if len(gt) == 0:
                break
            candidates = np.where(taken, -1.0, iou[i])
            j = int(np.argmax(candidates))
            if candidates[j] >= iou_threshold:
                taken[j] = True
                hits[i] = True
        ignored = in_ignore_region(_boxes(dets), ignores, iou_threshold) & ~hits
        for det, hit, skip in zip(dets, hits, ignored, strict=True):
            if not skip:
                tally.scores.append(det.score)
                tally.hits.append(bool(hit))


def average_precision(hits: np.ndarray, gt: int) -> float | None:
    """VOC all-point interpolated AP of detections (hits best score first) against ``gt`` objects."""
    if gt == 0:
        return None
    tp = np.cumsum(hits)
    fp = np.cumsum(~hits)
    recall = np.concatenate([[0.0], tp / gt, [1.0]])
    precision = np.concatenate([[0.0], tp / np.maximum(tp + fp, 1), [0.0]])
    precision = np.maximum.accumulate(precision[::-1])[::-1]
    steps = np.nonzero(recall[1:] != recall[:-1])[0]
    return float(np.sum((recall[steps + 1] - recall[steps]) * precision[steps + 1]))


def ratios(tp: int, fp: int, fn: int) -> dict[str, float | None]:
    """CM, CR and Q (None where undefined)."""
    return {
        "CM": tp / (tp + fn) if tp + fn else None,
        "CR": tp / (tp + fp) if tp + fp else None,
        "Q": tp / (tp + fp + fn) if tp + fp + fn else None,
    }


def summarise(tallies: Mapping[str, ClassTally], score_threshold: float) -> dict[str, Any]:
    """CM, CR, Q (pooled over classes, at ``score_threshold``), mAP50 and the per-class figures."""
    per_class: dict[str, Any] = {}
    total = np.zeros(3, np.int64)
    aps = []
    for cls, tally in tallies.items():
        scores, hits = tally.sorted()
        ap = average_precision(hits, tally.gt)
        above = scores >= score_threshold
        tp = int(np.sum(hits & above))
        fp = int(np.sum(~hits & above))
        fn = tally.gt - tp
        total += (tp, fp, fn)
        per_class[cls] = {"TP": tp, "FP": fp, "FN": fn, "GT": tally.gt, **ratios(tp, fp, fn), "AP50": ap}
        if ap is not None:
            aps.append(ap)
    tp, fp, fn = (int(v) for v in total)
    return {
        **ratios(tp, fp, fn),
        "mAP50": float(np.mean(aps)) if aps else None,
        "TP": tp,
        "FP": fp,
        "FN": fn,
        "score_threshold": score_threshold,
        "per_class": per_class,
    }


def best_threshold(tallies: Mapping[str, ClassTally], minimum: float = 0.0) -> tuple[float, float]:
    """(score threshold, Q) maximising Q pooled over classes; thresholds are the detections' own scores."""
    scores = np.concatenate([np.asarray(t.scores, np.float64) for t in tallies.values()] or [np.zeros(0)])
    hits = np.concatenate([np.asarray(t.hits, bool) for t in tallies.values()] or [np.zeros(0, bool)])
    gt = sum(t.gt for t in tallies.values())
    keep = scores >= minimum
    scores, hits = scores[keep], hits[keep]
    if scores.size == 0:
        return minimum, 0.0
    order = np.argsort(-scores, kind="stable")
    scores, hits = scores[order], hits[order]
    tp = np.cumsum(hits)
    fp = np.cumsum(~hits)
    last = np.nonzero(np.append(scores[1:] != scores[:-1], True))[0]
    q = tp[last] / (fp[last] + gt)
    best = int(np.argmax(q))
    return float(scores[last[best]]), float(q[best])


def pr_curves(tallies: Mapping[str, ClassTally]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(recall, precision) arrays per class with ground truth."""
    curves = {}
    for cls, tally in tallies.items():
        if tally.gt == 0:
            continue
        _, hits = tally.sorted()
        tp = np.cumsum(hits)
        curves[cls] = (tp / tally.gt, tp / np.arange(1, len(hits) + 1))
    return curves


def read_image(path: Path) -> np.ndarray:
    """An image file as 8-bit grey (one-channel files) or BGR."""
    image = cv2.imread(str(path), cv2.IMREAD_ANYCOLOR)
    if image is None:
        raise ValueError(f"cannot read image {path}")
    return image


def run_detector(
    detector: Detector,
    samples: Sequence[Sample],
    *,
    classes: Sequence[str] = PLATFORM_CLASSES,
    iou_threshold: float = 0.5,
    score_floor: float = 0.01,
    label_map: ClassMap | None = None,
    progress: bool = True,
) -> dict[str, ClassTally]:
    """Run ``detector`` on every sample with its threshold lowered to ``score_floor`` (for the PR curve),
    restoring it afterwards, and tally the matches."""
    tallies: dict[str, ClassTally] = {cls: ClassTally() for cls in classes}
    operating = detector.score_threshold
    detector.score_threshold = min(operating, score_floor)
    try:
        for sample in tqdm(samples, desc=f"evaluating {detector.name}", unit="img", disable=not progress):
            found = detector.detect(read_image(sample.image))
            match_image(found, sample, classes, tallies, iou_threshold, label_map)
    finally:
        detector.score_threshold = operating
    return tallies


def evaluate(
    images_dir: Path | str | Sequence[Path | str],
    labels_dir: Path | str | Sequence[Path | str],
    fmt: Format,
    detector_name: str | None = None,
    *,
    split: Path | str | None = None,
    class_map: Mapping[str, str | None] | None = None,
    names: Sequence[str] | None = None,
    iou_threshold: float = 0.5,
    score_threshold: float | None = None,
    score_floor: float = 0.01,
    plot: Path | str | None = None,
    progress: bool = True,
    detector: Detector | None = None,
    models_dir: Path | None = None,
    slicing: SlicingConfig | None = None,
) -> dict[str, Any]:
    """Evaluate a detector on an annotated image set; returns CM, CR, Q, mAP50, per_class and counts.

    ``images_dir`` and ``labels_dir`` may be lists of equal length (several sequences, pooled); one labels
    entry serves every images folder (a COCO file covering them all).

    ``detector_name`` picks the detector (see ``registry.build_detector``); None picks the one a camera of
    that kind would use (the thermal model for one-channel frames). ``score_threshold`` overrides the
    detector's operating point for CM/CR/Q; ``plot`` writes a precision-recall PNG there; ``slicing`` runs
    the detector on tiles as a camera with these slicing settings would (``services.detection.slicing``).
    """
    image_dirs = [images_dir] if isinstance(images_dir, (str, Path)) else list(images_dir)
    label_dirs = [labels_dir] if isinstance(labels_dir, (str, Path)) else list(labels_dir)
    if len(label_dirs) == 1:
        label_dirs *= len(image_dirs)
    if len(label_dirs) != len(image_dirs):
        raise ValueError(f"{len(image_dirs)} image folders but {len(label_dirs)} label folders")
    samples = [
        sample
        for images, labels in zip(image_dirs, label_dirs, strict=True)
        for sample in load_dataset(images, labels, fmt, split=split, class_map=class_map, names=names)
    ]
    if not samples:
        raise ValueError(f"no images in {images_dir}")
    if detector is None:
        detector_name = detector_name or default_detector_name(read_image(samples[0].image))
        detector = build_detector(detector_name, models_dir=models_dir)
    if slicing is not None:
        detector = SlicedDetector(detector, slicing)
    tallies = run_detector(
        detector,
        samples,
        iou_threshold=iou_threshold,
        score_floor=score_floor,
        label_map=ClassMap(class_map),
        progress=progress,
    )
    operating = detector.score_threshold if score_threshold is None else score_threshold
    result = summarise(tallies, operating)
    result.update(detector=detector.name, images=len(samples), iou_threshold=iou_threshold)
    result["slicing"] = slicing.model_dump(mode="json") if slicing is not None else None
    if plot is not None:
        save_pr_plot(
            pr_curves(tallies), {c: v["AP50"] for c, v in result["per_class"].items()}, Path(plot), detector.name
        )
        result["pr_plot"] = str(plot)
    return result


def save_pr_plot(
    curves: Mapping[str, tuple[np.ndarray, np.ndarray]], ap: Mapping[str, float | None], path: Path, title: str
) -> Path:
    """Precision against recall of each class, its AP@0.5 in the legend, as a PNG."""
    legend = {(f"{name} AP50={ap[name]:.3f}" if ap.get(name) is not None else name): c for name, c in curves.items()}
    return plots.curves(path, title, legend, xlabel="recall", ylabel="precision", legend="lower left")
