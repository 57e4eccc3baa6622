"""``inus eval tracking`` (OTB/UAV123 sequences) and ``inus eval mot`` (MOT sequences with the project's detector)."""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from evaluation.tracking.evaluate import eval_mot_sequence, eval_sequences
from services.tracking.boxes import ScoredBox


def add_tracking_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of ``inus eval tracking``."""
    parser.add_argument("--sequence", action="append", required=True, help="OTB-style sequence folder (repeatable)")
    parser.add_argument("--tracker", action="append", help="tracker kind (repeatable; default: every available)")
    parser.add_argument("--plot", type=Path, help="success plot PNG to write")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run_tracking(args: argparse.Namespace) -> int:
    """Success AUC, precision at 20 px and frames/s of every tracker."""
    result = eval_sequences(args.sequence, args.tracker, plot=args.plot, progress=not args.no_progress)
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{'tracker':<12}{'success AUC':>12}{'prec@20px':>11}{'fps':>9}")
        for name, row in result["trackers"].items():
            print(f"{name:<12}{row['success_auc']:>12.3f}{row['precision_20px']:>11.3f}{row['fps']:>9.1f}")
    return 0


def add_mot_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of ``inus eval mot``."""
    parser.add_argument("--sequence", action="append", required=True, help="MOT-style folder (gt/gt.txt + images)")
    parser.add_argument("--detector", help="detector name (default: by image kind)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run_mot(args: argparse.Namespace) -> int:
    """MOTA, IDF1 and HOTA of the multi-object tracker fed by the project's detector."""
    from services.detection.registry import build_detector, default_detector_name

    detectors: dict[str, object] = {}

    def detect(_index: int, image: np.ndarray) -> Sequence[ScoredBox]:
        name = args.detector or default_detector_name(image)
        if name not in detectors:
            detectors[name] = build_detector(name, threads=1)
        found = detectors[name].detect(image)  # type: ignore[attr-defined]
        return [ScoredBox((d.x1, d.y1, d.x2 - d.x1, d.y2 - d.y1), d.label, d.score) for d in found]

    results = {
        Path(folder).name: eval_mot_sequence(folder, detect, progress=not args.no_progress) for folder in args.sequence
    }
    print(json.dumps(results) if args.json else "\n".join(f"{k}: {v}" for k, v in results.items()))
    return 0
