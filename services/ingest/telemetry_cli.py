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
from pathlib import Path
from typing import TextIO

from shared.protocols.errors import Problem
from shared.protocols.file_cli import add_file_arguments, read_file_or_say

logger = logging.getLogger(__name__)

EXIT_OK, EXIT_DAMAGED, EXIT_UNREADABLE = 0, 1, 2


def build_parser() -> argparse.ArgumentParser:
    """Arguments of ``inus telemetry``."""
    parser = argparse.ArgumentParser(prog="inus telemetry", description=__doc__.splitlines()[0])
    add_file_arguments(parser, "telemetry file")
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
    read = read_file_or_say(args, "inus telemetry", err)
    if read is None:
        return EXIT_UNREADABLE
    samples, problems = read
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
