"""The one error the protocol parsers raise, and the problems they collect while reading on."""

from __future__ import annotations

import logging
from dataclasses import dataclass

logger = logging.getLogger(__name__)


def _where(offset: int | None, line: int | None) -> str:
    if line is not None:
        return f"line {line}"
    if offset is not None:
        return f"byte {offset}"
    return ""


class ProtocolError(ValueError):
    """Bytes that a protocol cannot accept; ``offset`` (bytes) or ``line`` says where."""

    def __init__(
        self, message: str, *, offset: int | None = None, line: int | None = None, fmt: str | None = None
    ) -> None:
        self.message = message
        self.offset = offset
        self.line = line
        self.fmt = fmt
        parts = [p for p in (fmt, _where(offset, line), message) if p]
        super().__init__(": ".join(parts))

    def to_problem(self) -> Problem:
        """The same finding as a problem record, for readers that keep going."""
        return Problem(self.message, offset=self.offset, line=self.line, fmt=self.fmt)


class Truncated(ProtocolError):
    """The bytes end before the structure they start does; a stream reader waits for more."""


@dataclass(frozen=True, slots=True)
class Problem:
    """Something wrong found while reading; the reader skipped it and went on."""

    message: str
    offset: int | None = None
    line: int | None = None
    fmt: str | None = None

    def __str__(self) -> str:
        return ": ".join(p for p in (self.fmt, _where(self.offset, self.line), self.message) if p)


def collapse(problems: list[Problem]) -> list[Problem]:
    """The problems with repeats of the same message folded into the first one ("and N more")."""
    first: dict[tuple[str | None, str], int] = {}
    counts: dict[tuple[str | None, str], int] = {}
    for i, problem in enumerate(problems):
        key = (problem.fmt, problem.message)
        first.setdefault(key, i)
        counts[key] = counts.get(key, 0) + 1
    out = []
    for key, i in sorted(first.items(), key=lambda kv: kv[1]):
        problem = problems[i]
        if counts[key] > 1:
            problem = Problem(
                f"{problem.message} (and {counts[key] - 1} more like it)",
                offset=problem.offset,
                line=problem.line,
                fmt=problem.fmt,
            )
        out.append(problem)
    return out
