"""Command line of the USV fusion evaluation (``inus eval usv`` delegates here; also ``python -m``)."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from evaluation.usv_fusion.evaluate import CLOSE_SEED0, EVAL_SEED0, METHODS, EvalSettings, evaluate, summary_json
from evaluation.usv_fusion.report import write_report
from services.usv_fusion.config import DEFAULT_MODEL
from services.usv_fusion.matcher import ModelError

logger = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the evaluation options to ``parser``."""
    parser.add_argument("--pairs", type=int, default=150, help="held-out detection scenes (default 150)")
    parser.add_argument("--close-pairs", type=int, default=60, help="extra close-USV scenes for matching (default 60)")
    parser.add_argument("--seed0", type=int, default=EVAL_SEED0, help=f"first detection seed (default {EVAL_SEED0})")
    parser.add_argument("--close-seed0", type=int, default=CLOSE_SEED0, help=f"first close-USV seed ({CLOSE_SEED0})")
    parser.add_argument("--model", type=Path, default=DEFAULT_MODEL, help="MGNN-DANet ONNX model")
    parser.add_argument(
        "--ablation-dir", type=Path, default=DEFAULT_MODEL.parent, help="folder of mgnn_danet_k{0..4}.onnx"
    )
    parser.add_argument("--no-ablation", action="store_true", help="skip the k = 0..4 ablation")
    parser.add_argument(
        "--methods", default=",".join(m.name for m in METHODS), help="comma-separated methods (ours is always run)"
    )
    parser.add_argument("--report", type=Path, default=Path("runs/usv_fusion/eval"), help="report folder")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Evaluate, write the report, print a summary (or the JSON object); 1 on a model error."""
    known = {m.name for m in METHODS}
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    unknown = [m for m in methods if m not in known]
    if unknown:
        print(f"unknown methods {unknown}; choose from {sorted(known)}", file=sys.stderr)
        return 2
    settings = EvalSettings(
        pairs=args.pairs,
        close_pairs=args.close_pairs,
        seed0=args.seed0,
        close_seed0=args.close_seed0,
        model=args.model,
        ablation_dir=None if args.no_ablation else args.ablation_dir,
        methods=methods,
        progress=not args.no_progress,
    )
    try:
        output = evaluate(settings)
    except ModelError as exc:
        print(f"eval usv: {exc}", file=sys.stderr)
        return 1
    path = write_report(output, args.report)
    if args.json:
        print(json.dumps(summary_json(output.tables)))
        return 0
    for name, row in output.tables["detection"].items():
        print(f"{name:<16} MDR {row['miss_detection_rate']}  FAR {row['false_alarm_rate']}")
    for name, row in output.tables["matching"].items():
        print(f"matching {name:<11} precision {row['precision']}  accuracy {row['accuracy']}")
    print(f"report: {path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m evaluation.usv_fusion.cli``."""
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    parser = argparse.ArgumentParser(prog="inus eval usv", description=__doc__)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
