"""``inus telemetry FILE``: print any telemetry file (tlog, DataFlash, ULog, KLV, MPEG-TS, DJI SRT, JSON lines).

One normalized ``Telemetry`` sample per line on standard output. What was found on the way goes to standard
error, each finding with its place (byte offset or line), then one summary line: damage (parts that could
not be read) and notes (intact content that is incomplete: a position before the first attitude, a cue
without a GPS fix). Exit status: 0 when samples were read and nothing was damaged (notes or not), 1 when
some of the file was damaged (the readable samples are still printed), 2 when nothing could be read.
A reader that closes the pipe early (``| head``) ends the output quietly.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from collections.abc import Iterable
from datetime import datetime, timedelta
from pathlib import Path
from typing import TextIO, get_args

from shared.protocols import ProtocolError, TelemetryFormat, read_telemetry_file
from shared.protocols.errors import Problem

logger = logging.getLogger(__name__)

EXIT_OK, EXIT_DAMAGED, EXIT_UNREADABLE = 0, 1, 2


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


def summary(count: int, problems: list[Problem]) -> str:
    """``N samples read; D damaged parts; W notes`` (the parts that are there)."""
    damaged = sum(1 for p in problems if p.is_damage)
    notes = len(problems) - damaged
    parts = [f"{count} samples read"]
    if damaged:
        parts.append(f"{damaged} damaged part{'s' if damaged != 1 else ''} skipped")
    if notes:
        parts.append(f"{notes} note{'s' if notes != 1 else ''}")
    return "; ".join(parts)


def _label(problem: Problem) -> str:
    return f"{'damage' if problem.is_damage else 'note'}: {problem}"


def _write_samples(out: TextIO, lines: Iterable[bytes]) -> bool:
    """Write the JSON lines; False when the reader went away (a closed pipe)."""
    try:
        for line in lines:
            out.write(line.decode())
            out.write("\n")
        out.flush()
    except BrokenPipeError:
        _silence(out)
        return False
    return True


def _silence(out: TextIO) -> None:
    """Point the closed stream at /dev/null so that the interpreter's last flush does not fail."""
    try:
        fd = out.fileno()
    except (OSError, ValueError):
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)


def run(argv: list[str] | None, out: TextIO, err: TextIO) -> int:
    """Read the file, write samples to ``out`` and findings to ``err``; returns the exit status."""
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
    _write_samples(out, (sample.to_json() for sample in samples))
    for problem in problems:
        print(f"inus telemetry: {path}: {_label(problem)}", file=err)
    if not samples:
        print(f"inus telemetry: {path}: no readable telemetry sample", file=err)
        return EXIT_UNREADABLE
    if problems:
        print(f"inus telemetry: {path}: {summary(len(samples), problems)}", file=err)
    return EXIT_DAMAGED if any(p.is_damage for p in problems) else EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``inus telemetry``."""
    return run(argv, sys.stdout, sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
