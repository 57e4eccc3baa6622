"""Tracker evaluation: OTB/UAV123 success AUC, precision at 20 px and speed; MOTA, IDF1 and HOTA for MOT."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import cv2
import motmetrics
import numpy as np
from tqdm import tqdm

from evaluation import plots
from evaluation.tracking.hota import hota
from evaluation.tracking.sequences import OtbSequence, SequenceError, load_mot_sequence, load_otb, read_mot
from services.tracking.boxes import ScoredBox, as_box, iou_matrix
from services.tracking.mot import ByteTracker, MotConfig
from services.tracking.trackers import TrackerKind, TrackerModels, available_kinds, create_tracker, parse_kind

logger = logging.getLogger(__name__)

THRESHOLDS = np.linspace(0.0, 1.0, 21)
PRECISION_PX = 20.0


def _valid(boxes: np.ndarray) -> np.ndarray:
    return np.all(np.isfinite(boxes), axis=1) & (boxes[:, 2] > 0) & (boxes[:, 3] > 0)


def overlaps(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per-frame IoU of predicted and true boxes (0 where the prediction is missing)."""
    out = np.zeros(len(gt))
    ok = _valid(pred) & _valid(gt)
    out[ok] = [iou_matrix(p[None], g[None])[0, 0] for p, g in zip(pred[ok], gt[ok], strict=True)]
    return out


def center_errors(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per-frame distance of box centres in pixels (infinite where the prediction is missing)."""
    pc = pred[:, :2] + pred[:, 2:] / 2.0
    gc = gt[:, :2] + gt[:, 2:] / 2.0
    err = np.linalg.norm(pc - gc, axis=1)
    return np.where(_valid(pred), err, np.inf)


def success_curve(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Fraction of frames (with a true box) whose IoU exceeds each threshold of :data:`THRESHOLDS`."""
    keep = _valid(gt)
    ious = overlaps(pred[keep], gt[keep])
    if not len(ious):
        return np.zeros(len(THRESHOLDS))
    return np.array([(ious > t).mean() for t in THRESHOLDS])


def precision(pred: np.ndarray, gt: np.ndarray, pixels: float = PRECISION_PX) -> float:
    """Fraction of frames (with a true box) whose centre error is at most ``pixels``."""
    keep = _valid(gt)
    errors = center_errors(pred[keep], gt[keep])
    return float((errors <= pixels).mean()) if len(errors) else 0.0


def _read(path: Path) -> np.ndarray:
    image = cv2.imread(str(path))
    if image is None:
        raise SequenceError(f"could not read frame {path}")
    return image


def run_tracker(
    sequence: OtbSequence, kind: TrackerKind, models: TrackerModels, progress: tqdm | None = None
) -> tuple[np.ndarray, float, int]:
    """One-pass run from the first frame with a true box; returns boxes per frame, seconds and updates.

    The first frame's result is its true box, as in the OTB toolkit; a failed update gives a missing box.
    """
    result = np.full((len(sequence.frames), 4), np.nan)
    start = int(np.argmax(_valid(sequence.boxes)))
    tracker = create_tracker(kind, models)
    tracker.init(_read(sequence.frames[start]), as_box(sequence.boxes[start]))
    result[start] = sequence.boxes[start]
    seconds, updates = 0.0, 0
    for i in range(start + 1, len(sequence.frames)):
        frame = _read(sequence.frames[i])
        began = time.perf_counter()
        ok, box, _score = tracker.update(frame)
        seconds += time.perf_counter() - began
        updates += 1
        if ok:
            result[i] = box
        if progress is not None:
            progress.update(1)
    return result, seconds, updates


def eval_sequences(
    sequence_dirs: Sequence[Path | str],
    trackers: Iterable[str | TrackerKind] | None = None,
    *,
    models: TrackerModels | None = None,
    plot: Path | None = None,
    progress: bool = True,
) -> dict[str, dict[str, dict[str, float]]]:
    """Evaluate trackers on OTB/UAV123-style sequences.

    Success AUC and precision are averaged over sequences (each sequence weighs the same); fps counts
    tracker updates only (no image reading). ``plot`` writes the success plot PNG there.
    """
    models = models or TrackerModels()
    kinds = [parse_kind(str(k)) for k in trackers] if trackers is not None else available_kinds(models)
    sequences = [load_otb(Path(d)) for d in sequence_dirs]
    total = len(kinds) * sum(len(s.frames) - 1 for s in sequences)
    curves: dict[str, np.ndarray] = {}
    out: dict[str, dict[str, float]] = {}
    with tqdm(total=total, desc="tracking eval", unit="frame", disable=not progress) as bar:
        for kind in kinds:
            per_seq_curves, precisions, seconds, updates = [], [], 0.0, 0
            for seq in sequences:
                bar.set_postfix_str(f"{kind.value} {seq.name}")
                boxes, spent, count = run_tracker(seq, kind, models, bar)
                per_seq_curves.append(success_curve(boxes, seq.boxes))
                precisions.append(precision(boxes, seq.boxes))
                seconds, updates = seconds + spent, updates + count
            curves[kind.value] = np.mean(per_seq_curves, axis=0)
            out[kind.value] = {
                "success_auc": round(float(curves[kind.value].mean()), 4),
                "precision_20px": round(float(np.mean(precisions)), 4),
                "fps": round(updates / seconds, 1) if seconds > 0 else 0.0,
            }
    if plot is not None:
        names = ", ".join(s.name for s in sequences)
        ranked = sorted(curves.items(), key=lambda item: -float(np.mean(item[1])))  # best first, AUC in the legend
        series = {f"{name} [{float(np.mean(curve)):.3f}]": (THRESHOLDS, curve) for name, curve in ranked}
        plots.curves(Path(plot), f"Success plot: {names}"[:60], series, xlabel="IoU threshold", ylabel="success rate")
    return {"trackers": out}


def _track(frames: Iterable[tuple[Sequence[ScoredBox], np.ndarray | None]], config: MotConfig | None) -> np.ndarray:
    """MOT rows (frame from 1, id, x, y, w, h) of the confirmed tracks over (detections, image) per frame."""
    tracker = ByteTracker(config)
    rows = []
    for t, (dets, image) in enumerate(frames):
        for det, track_id in zip(dets, tracker.update(dets, image), strict=True):
            if track_id is not None:
                rows.append((t + 1, track_id, *det.box))
    return np.array(rows, dtype=np.float64).reshape(-1, 6)


def track_detections(
    detections: Sequence[Sequence[ScoredBox]],
    frames: Sequence[np.ndarray | None] | None = None,
    config: MotConfig | None = None,
) -> np.ndarray:
    """Run the multi-object tracker over per-frame detections (and their images, for ego-motion)."""
    images = frames if frames is not None else [None] * len(detections)
    return _track(zip(detections, images, strict=True), config)


Detect = Callable[[int, np.ndarray], Sequence[ScoredBox]]


def eval_mot_sequence(
    folder: Path | str, detect: Detect, config: MotConfig | None = None, *, progress: bool = True
) -> dict[str, float]:
    """Detect (``detect(frame_index, image)``), track and score one MOT-style sequence folder."""
    sequence = load_mot_sequence(Path(folder))
    paths = tqdm(sequence.frames, desc=f"mot {sequence.name}", unit="frame", disable=not progress)

    def frames() -> Iterable[tuple[Sequence[ScoredBox], np.ndarray]]:
        for t, path in enumerate(paths):
            image = _read(path)
            yield detect(t, image), image

    return eval_mot(sequence.truth, _track(frames(), config))


def _rows(source: np.ndarray | Path | str, ground_truth: bool) -> np.ndarray:
    if isinstance(source, str | Path):
        return read_mot(Path(source), ground_truth=ground_truth)
    rows = np.asarray(source, dtype=np.float64)
    return rows.reshape(0, 6) if rows.size == 0 else rows[:, :6]


def eval_mot(
    gt: np.ndarray | Path | str, predictions: np.ndarray | Path | str, iou_threshold: float = 0.5
) -> dict[str, float]:
    """MOTA, IDF1 (py-motmetrics, IoU >= ``iou_threshold``) and HOTA of MOT rows or MOT-style files."""
    truth, pred = _rows(gt, True), _rows(predictions, False)
    accumulator = motmetrics.MOTAccumulator(auto_id=False)
    for frame in np.union1d(truth[:, 0], pred[:, 0]):
        g, p = truth[truth[:, 0] == frame], pred[pred[:, 0] == frame]
        sim = iou_matrix(g[:, 2:6], p[:, 2:6])
        dist = np.where(sim >= iou_threshold, 1.0 - sim, np.nan)
        accumulator.update(g[:, 1].astype(int), p[:, 1].astype(int), dist, frameid=int(frame))
    names = ["mota", "motp", "idf1", "num_switches", "num_false_positives", "num_misses", "precision", "recall"]
    summary = motmetrics.metrics.create().compute(accumulator, metrics=names, name="sequence")
    row = summary.loc["sequence"]
    result = {
        "mota": float(row["mota"]),
        "idf1": float(row["idf1"]),
        "motp_iou": float(1.0 - row["motp"]) if np.isfinite(row["motp"]) else 0.0,
        "id_switches": int(row["num_switches"]),
        "false_positives": int(row["num_false_positives"]),
        "misses": int(row["num_misses"]),
        "precision": float(row["precision"]),
        "recall": float(row["recall"]),
        "gt_boxes": len(truth),
        "gt_ids": len(np.unique(truth[:, 1])),
    }
    result.update(hota(truth, pred))
    return result
