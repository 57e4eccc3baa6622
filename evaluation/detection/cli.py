"""Command line of the detection evaluation (``inus eval detection`` delegates here; also ``python -m``)."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Any

from evaluation.detection.datasets import FORMATS
from evaluation.detection.evaluate import evaluate
from services.detection.slicing import SlicingConfig

logger = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the evaluation options to ``parser``."""
    parser.add_argument(
        "--images", type=Path, action="append", required=True, help="folder of images (repeatable: pooled)"
    )
    parser.add_argument(
        "--labels",
        type=Path,
        action="append",
        required=True,
        help="annotations folder (COCO: the .json file); one per --images, or one for all",
    )
    parser.add_argument("--format", choices=FORMATS, required=True, help="annotation format")
    parser.add_argument(
        "--detector",
        help="thermal | rgb | obia | yolo:PATH | retinanet:PATH | PATH.onnx | PATH.yaml "
        "(default: thermal for one-channel images, else rgb)",
    )
    parser.add_argument("--split", type=Path, help="text file of the image names to use (e.g. val.txt)")
    parser.add_argument("--iou", type=float, default=0.5, help="IoU for a match (default 0.5)")
    parser.add_argument("--score-threshold", type=float, help="operating threshold (default: the detector's)")
    parser.add_argument("--plot", type=Path, help="write the precision-recall plot (PNG) here")
    parser.add_argument(
        "--slice",
        type=_slicing,
        metavar="WxH:OVERLAP[:nofull]",
        help="sliced inference: W x H tiles overlapping by OVERLAP px, plus the downscaled frame unless "
        ":nofull (e.g. 1280x720:128; off by default)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _slicing(text: str) -> SlicingConfig:
    try:
        return SlicingConfig.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def _tiles(slicing: dict[str, Any]) -> str:
    height, width = slicing["tile"]
    return f"{width}x{height}:{slicing['overlap']}" + ("" if slicing["full_frame"] else ":nofull")


def _fmt(value: float | None) -> str:
    return "  n/a" if value is None else f"{value:.3f}"


def render(result: dict[str, Any]) -> str:
    """A short human-readable table of an evaluation result."""
    lines = [
        f"detector {result['detector']}  images {result['images']}  IoU {result['iou_threshold']}  "
        f"threshold {result['score_threshold']:.4f}"
        + (f"  sliced {_tiles(result['slicing'])}" if result.get("slicing") else ""),
        f"{'class':<10} {'GT':>6} {'TP':>6} {'FP':>6} {'FN':>6} {'CM':>6} {'CR':>6} {'Q':>6} {'AP50':>6}",
    ]
    for name, c in result["per_class"].items():
        lines.append(
            f"{name:<10} {c['GT']:>6} {c['TP']:>6} {c['FP']:>6} {c['FN']:>6} {_fmt(c['CM']):>6} {_fmt(c['CR']):>6} "
            f"{_fmt(c['Q']):>6} {_fmt(c['AP50']):>6}"
        )
    gt = sum(c["GT"] for c in result["per_class"].values())
    lines.append(
        f"{'all':<10} {gt:>6} {result['TP']:>6} {result['FP']:>6} {result['FN']:>6} {_fmt(result['CM']):>6} "
        f"{_fmt(result['CR']):>6} {_fmt(result['Q']):>6} {_fmt(result['mAP50']):>6}  (AP column: mAP50)"
    )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Evaluate as ``args`` say and print the result; returns the exit status."""
    result = evaluate(
        args.images,
        args.labels,
        args.format,
        args.detector,
        split=args.split,
        iou_threshold=args.iou,
        score_threshold=args.score_threshold,
        plot=args.plot,
        progress=not args.no_progress,
        slicing=args.slice,
    )
    print(json.dumps(result) if args.json else render(result))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m evaluation.detection.cli``."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    parser = argparse.ArgumentParser(prog="inus eval detection", description="Evaluate a detector: CM, CR, Q, mAP@0.5")
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
