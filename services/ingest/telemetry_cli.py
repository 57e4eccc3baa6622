"""``inus telemetry FILE``: print a telemetry file (tlog, KLV, MPEG-TS, DJI SRT, JSON lines) as JSON lines.

One normalized ``Telemetry`` sample per line on standard output. What was wrong with the file goes to
standard error, each finding with its place (byte offset or line). Exit status: 0 when every part was read,
1 when some of it was damaged (the readable samples are still printed), 2 when nothing could be read.
"""

from __future__ import annotations

import argparse
import logging
import sys
from datetime import datetime, timedelta
from pathlib import Path
from typing import TextIO, get_args

from shared.protocols import ProtocolError, TelemetryFormat, read_telemetry_file

logger = logging.getLogger(__name__)

EXIT_OK, EXIT_PROBLEMS, EXIT_UNREADABLE = 0, 1, 2


def _start_time(text: str) -> datetime:
    value = datetime.fromisoformat(text)
    if value.tzinfo is None:
        raise argparse.ArgumentTypeError("give the time zone, e.g. 2024-05-01T10:00:00+00:00")
    return value


def build_parser() -> argparse.ArgumentParser:
    """Arguments of ``inus telemetry``."""
    parser = argparse.ArgumentParser(prog="inus telemetry", description=__doc__.splitlines()[0])
    parser.add_argument("file", type=Path, help="telemetry file")
    parser.add_argument("--format", choices=get_args(TelemetryFormat), help="skip detection and read as this format")
    parser.add_argument("--asset", help="asset name in the samples (default: from the file name)")
    parser.add_argument("--utc-offset", type=float, default=0.0, help="time zone of DJI SRT clocks (hours)")
    parser.add_argument("--start-time", type=_start_time, help="anchor for SRT files without a clock (ISO 8601)")
    return parser


def run(argv: list[str] | None, out: TextIO, err: TextIO) -> int:
    """Read the file, write samples to ``out`` and problems to ``err``; returns the exit status."""
    args = build_parser().parse_args(argv)
    path: Path = args.file
    try:
        samples, problems = read_telemetry_file(
            path,
            asset=args.asset,
            fmt=args.format,
            utc_offset=timedelta(hours=args.utc_offset),
            start_time=args.start_time,
        )
    except ProtocolError as exc:
        print(f"inus telemetry: {path}: {exc}", file=err)
        return EXIT_UNREADABLE
    except OSError as exc:
        print(f"inus telemetry: cannot read {path}: {exc.strerror or exc}", file=err)
        return EXIT_UNREADABLE
    for sample in samples:
        out.write(sample.to_json().decode() + "\n")
    for problem in problems:
        print(f"inus telemetry: {path}: {problem}", file=err)
    if not samples:
        print(f"inus telemetry: {path}: no readable telemetry sample", file=err)
        return EXIT_UNREADABLE
    if problems:
        print(f"inus telemetry: {path}: {len(samples)} samples read, {len(problems)} problems", file=err)
        return EXIT_PROBLEMS
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``inus telemetry``."""
    return run(argv, sys.stdout, sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
