"""The command-line side of reading a telemetry file, shared by the tools that take one (``inus telemetry``,
``inus georef``): the same arguments, the same reading, the same messages when the file cannot be read."""

from __future__ import annotations

import argparse
from datetime import datetime, timedelta
from pathlib import Path
from typing import TextIO, get_args

from shared.contracts.telemetry import Telemetry
from shared.protocols.detect import TelemetryFormat
from shared.protocols.errors import Problem, ProtocolError
from shared.protocols.reader import read_telemetry_file


def start_time(text: str) -> datetime:
    """An ISO 8601 time with its zone (argparse type); a naive time is refused."""
    value = datetime.fromisoformat(text)
    if value.tzinfo is None:
        raise argparse.ArgumentTypeError("give the time zone, e.g. 2024-05-01T10:00:00+00:00")
    return value


def add_file_arguments(parser: argparse.ArgumentParser, file_help: str) -> None:
    """The file and how to read it: ``file``, ``--format``, ``--asset``, ``--utc-offset``, ``--start-time``."""
    parser.add_argument("file", type=Path, help=file_help)
    parser.add_argument("--format", choices=get_args(TelemetryFormat), help="skip detection and read as this format")
    parser.add_argument("--asset", help="asset name in the samples (default: from the file name)")
    parser.add_argument("--utc-offset", type=float, default=0.0, help="time zone of DJI SRT clocks (hours)")
    parser.add_argument("--start-time", type=start_time, help="anchor for SRT files without a clock (ISO 8601)")


def read_file_or_say(args: argparse.Namespace, prog: str, err: TextIO) -> tuple[list[Telemetry], list[Problem]] | None:
    """The file's samples and problems, as the arguments of :func:`add_file_arguments` ask; None (said on
    ``err``, prefixed with ``prog``) when the file cannot be read or its format is not recognised."""
    path: Path = args.file
    try:
        return read_telemetry_file(
            path,
            asset=args.asset,
            fmt=args.format,
            utc_offset=timedelta(hours=args.utc_offset),
            start_time=args.start_time,
        )
    except ProtocolError as exc:
        print(f"{prog}: {path}: {exc}", file=err)
    except OSError as exc:
        print(f"{prog}: cannot read {path}: {exc.strerror or exc}", file=err)
    return None
