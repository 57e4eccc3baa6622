"""The platform's own telemetry file: one ``Telemetry`` JSON object per line."""

from __future__ import annotations

import logging
from collections.abc import Iterable
from typing import BinaryIO

from pydantic import ValidationError

from shared.contracts.telemetry import Telemetry
from shared.protocols.errors import Problem
from shared.protocols.sample import validation_detail

logger = logging.getLogger(__name__)


def dumps_jsonl(samples: Iterable[Telemetry]) -> bytes:
    """JSON-lines bytes of the samples, one per line."""
    return b"".join(sample.to_json() + b"\n" for sample in samples)


def write_jsonl(samples: Iterable[Telemetry], out: BinaryIO) -> int:
    """Write the samples as JSON lines; returns how many were written."""
    count = 0
    for sample in samples:
        out.write(sample.to_json() + b"\n")
        count += 1
    return count


def parse_jsonl(data: bytes | str) -> tuple[list[Telemetry], list[Problem]]:
    """Every valid sample of a JSON-lines text, and a problem (with its line number) for each bad line."""
    problems: list[Problem] = []
    text = data.decode("utf-8-sig", errors="replace") if isinstance(data, bytes) else data
    samples: list[Telemetry] = []
    lines = text.splitlines()
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            samples.append(Telemetry.model_validate_json(line))
        except ValidationError as exc:
            cut = number == len(lines) and not text.endswith("\n")
            hint = " (last line cut short?)" if cut else ""
            message = f"not a telemetry sample{hint}: {validation_detail(exc)}"
            problems.append(Problem(message, line=number, fmt="jsonl"))
    return samples, problems
