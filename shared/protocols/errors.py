"""The one error the protocol parsers raise, and the problems they collect while reading on.

A problem is either *damage* (bytes or text that could not be read: a bad checksum, a cut-short record,
garbage between packets, a value the contract refuses) or a *note* about intact content (a position
without attitude, a cue without a GPS fix, a second system ignored). Tools exit non-zero for damage only.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from enum import StrEnum
from typing import ClassVar

logger = logging.getLogger(__name__)


def _where(offset: int | None, line: int | None) -> str:
    if line is not None:
        return f"line {line}"
    if offset is not None:
        return f"byte {offset}"
    return ""


class Severity(StrEnum):
    """How bad a problem is."""

    DAMAGE = "damage"
    """Part of the input could not be read (and was skipped)."""
    NOTE = "note"
    """The input is intact; something in it is incomplete or was left aside on purpose."""


class ProtocolError(ValueError):
    """Bytes that a protocol cannot accept; ``offset`` (bytes) or ``line`` says where."""

    severity: ClassVar[Severity] = Severity.DAMAGE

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
        return Problem(self.message, offset=self.offset, line=self.line, fmt=self.fmt, severity=self.severity)


class Truncated(ProtocolError):
    """The bytes end before the structure they start does; a stream reader waits for more."""


class Incomplete(ProtocolError):
    """Intact input that does not carry what a sample needs (yet); recorded as a note, not as damage."""

    severity: ClassVar[Severity] = Severity.NOTE


@dataclass(frozen=True, slots=True)
class Problem:
    """Something found while reading; the reader skipped or completed it and went on."""

    message: str
    offset: int | None = None
    line: int | None = None
    fmt: str | None = None
    severity: Severity = Severity.DAMAGE

    @property
    def is_damage(self) -> bool:
        """Whether part of the input could not be read."""
        return self.severity is Severity.DAMAGE

    def __str__(self) -> str:
        return ": ".join(p for p in (self.fmt, _where(self.offset, self.line), self.message) if p)


def note(message: str, *, offset: int | None = None, line: int | None = None, fmt: str | None = None) -> Problem:
    """A problem of severity NOTE: intact input with something incomplete in it."""
    return Problem(message, offset=offset, line=line, fmt=fmt, severity=Severity.NOTE)


def collapse(problems: list[Problem]) -> list[Problem]:
    """The problems with repeats of the same message folded into the first one ("and N more")."""
    first: dict[tuple[str | None, str, Severity], int] = {}
    counts: dict[tuple[str | None, str, Severity], int] = {}
    for i, problem in enumerate(problems):
        key = (problem.fmt, problem.message, problem.severity)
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
                severity=problem.severity,
            )
        out.append(problem)
    return out
