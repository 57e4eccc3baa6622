"""The ``inus`` command: start any service, the local stack, and the platform's tools."""

from __future__ import annotations

import argparse
import importlib.util
import json
import logging
import runpy
import sys
from collections.abc import Callable
from pathlib import Path

SERVICES = ("ingest", "detection", "tracking", "localization", "usv_fusion", "backend", "sim", "stack")

Command = Callable[[argparse.Namespace], int]


def _run_service(args: argparse.Namespace) -> int:
    """Start one service as ``python -m services.<name>`` would, passing the remaining arguments."""
    module = f"services.{args.service}"
    if importlib.util.find_spec(f"{module}.__main__") is None:
        print(f"inus: service {args.service!r} has no entry point ({module}.__main__)", file=sys.stderr)
        return 2
    sys.argv = [module, *args.rest]
    runpy.run_module(module, run_name="__main__", alter_sys=True)
    return 0


def _rest(args: argparse.Namespace) -> list[str]:
    """A tool's own arguments (``inus TOOL -- --help`` passes ``--help`` on)."""
    rest: list[str] = args.rest
    return rest[1:] if rest[:1] == ["--"] else rest


def _telemetry(args: argparse.Namespace) -> int:
    from services.ingest.telemetry_cli import main as telemetry_main

    return telemetry_main(_rest(args))


def _ingest_file(args: argparse.Namespace) -> int:
    from services.ingest.ingest_file_cli import main as ingest_file_main

    return ingest_file_main(_rest(args))


def _georef(args: argparse.Namespace) -> int:
    from services.localization.georef_cli import main as georef_main

    return georef_main(_rest(args))


def _eval(args: argparse.Namespace) -> int:
    from evaluation.cli import main as eval_main

    return eval_main(["--help"] if args.eval_help else args.rest)


def _schemas(args: argparse.Namespace) -> int:
    from shared.contracts import docgen

    return docgen.main([args.docs])


def _board(text: str) -> tuple[int, int]:
    cols, sep, rows = text.lower().partition("x")
    if not sep or not cols.isdigit() or not rows.isdigit() or int(cols) < 2 or int(rows) < 2:
        raise argparse.ArgumentTypeError(f"board must be COLSxROWS inner corners, e.g. 9x6, not {text!r}")
    return int(cols), int(rows)


def _calibrate(args: argparse.Namespace) -> int:
    """Calibrate a camera from chessboard images and write a validated calibration file."""
    from shared.geometry.calibration import CalibrationError, run_calibration

    try:
        report = run_calibration(Path(args.images), args.board, args.square, Path(args.out))
    except (CalibrationError, OSError) as exc:
        print(f"inus calibrate: {exc}", file=sys.stderr)
        return 1
    intr = report.intrinsics
    summary = {
        "output": str(report.output),
        "rms_reprojection_px": round(report.rms_reprojection_px, 4),
        "images_used": len(report.per_image_rms_px),
        "images_rejected": report.rejected,
        "fx": intr.fx,
        "fy": intr.fy,
        "cx": intr.cx,
        "cy": intr.cy,
    }
    print(json.dumps(summary, indent=2))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(prog="inus", description=__doc__)
    parser.add_argument("--log-level", default="INFO", help="logging level (DEBUG, INFO, WARNING...)")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="start one service in the foreground")
    run.add_argument("service", choices=SERVICES)
    run.add_argument("rest", nargs=argparse.REMAINDER, help="arguments for the service")
    run.set_defaults(func=_run_service)

    calibrate = sub.add_parser("calibrate", help="calibrate a camera from chessboard images")
    calibrate.add_argument("--images", required=True, help="folder of chessboard images")
    calibrate.add_argument("--board", type=_board, default=(9, 6), help="inner corners COLSxROWS (9x6)")
    calibrate.add_argument("--square", type=float, default=0.025, help="square size (m)")
    calibrate.add_argument("--out", default="calibration.json", help="calibration file to write")
    calibrate.set_defaults(func=_calibrate)

    telemetry = sub.add_parser(
        "telemetry",
        help="print any telemetry file (tlog, DataFlash, ULog, KLV, MPEG-TS, SRT, JSON lines) as normalized JSON lines",
    )
    telemetry.add_argument("rest", nargs=argparse.REMAINDER, help="FILE [options]; see inus telemetry -- --help")
    telemetry.set_defaults(func=_telemetry)

    ingest_file = sub.add_parser(
        "ingest-file", help="play a recorded video and its telemetry file through ingest, as if live"
    )
    ingest_file.add_argument(
        "rest", nargs=argparse.REMAINDER, help="VIDEO [TELEMETRY] [options]; see inus ingest-file -- --help"
    )
    ingest_file.set_defaults(func=_ingest_file)

    georef = sub.add_parser(
        "georef", help="ground points of each sample's image centre and corners, beside the sensor's reported ones"
    )
    georef.add_argument("rest", nargs=argparse.REMAINDER, help="FILE [options]; see inus georef -- --help")
    georef.set_defaults(func=_georef)

    evaluate = sub.add_parser(
        "eval", help="evaluate detectors, trackers or the USV fusion (inus eval -h)", add_help=False
    )
    evaluate.add_argument("-h", "--help", action="store_true", dest="eval_help", help="list the kinds")
    evaluate.add_argument("rest", nargs=argparse.REMAINDER, help="KIND [options]: detection, tracking, mot or usv")
    evaluate.set_defaults(func=_eval)

    schemas = sub.add_parser("schemas", help="write docs/schemas/*.json and docs/topics.md")
    schemas.add_argument("--docs", default="docs", help="docs folder")
    schemas.set_defaults(func=_schemas)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``inus`` console script."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=args.log_level.upper(), format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    func: Command = args.func
    return func(args)


if __name__ == "__main__":
    raise SystemExit(main())
