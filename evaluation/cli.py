"""``inus eval KIND ...``: each kind's command line, imported only when that kind runs."""

from __future__ import annotations

import argparse
import importlib
from dataclasses import dataclass


@dataclass(frozen=True)
class Kind:
    """Where one evaluation's command line lives: its module, the function adding its flags, the runner."""

    module: str
    add_arguments: str
    run: str
    help: str


KINDS = {
    "detection": Kind(
        "evaluation.detection.cli", "add_arguments", "run", "CM, CR, Q and mAP@0.5 on a labelled image set"
    ),
    "tracking": Kind(
        "evaluation.tracking.cli",
        "add_tracking_arguments",
        "run_tracking",
        "success AUC, precision@20px, fps on OTB/UAV123 sequences",
    ),
    "mot": Kind(
        "evaluation.tracking.cli", "add_mot_arguments", "run_mot", "MOTA, IDF1 and HOTA on MOT-style sequences"
    ),
    "usv": Kind(
        "evaluation.usv_fusion.cli",
        "add_arguments",
        "run",
        "MGNN-DANet against its baselines on simulated harbour scenes",
    ),
}


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``inus eval``: the kind, then that kind's own flags."""
    parser = argparse.ArgumentParser(
        prog="inus eval",
        description="Evaluate detectors, trackers or the USV fusion.",
        epilog="\n".join(f"{name}: {kind.help}" for name, kind in KINDS.items()) + "\n(inus eval KIND --help)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("kind", choices=KINDS)
    parser.add_argument("rest", nargs=argparse.REMAINDER, help="the kind's flags")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (kind first), import that kind's module, and run it."""
    args = build_parser().parse_args(argv)
    kind = KINDS[args.kind]
    module = importlib.import_module(kind.module)
    parser = argparse.ArgumentParser(prog=f"inus eval {args.kind}", description=kind.help)
    getattr(module, kind.add_arguments)(parser)
    code: int = getattr(module, kind.run)(parser.parse_args(args.rest))
    return code
