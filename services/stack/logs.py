"""Prefixed, optionally coloured log lines from every child, written whole from many threads."""

from __future__ import annotations

import logging
import os
import sys
import threading
from typing import TextIO

_PALETTE = ("36", "33", "35", "32", "34", "91", "96", "93", "95", "92", "94")
_RESET = "\x1b[0m"
STACK = "stack"


def want_color(stream: TextIO, requested: bool | None) -> bool:
    """Colour when asked, else when ``stream`` is a terminal and NO_COLOR is unset."""
    if requested is not None:
        return requested
    return stream.isatty() and "NO_COLOR" not in os.environ


class PrefixedPrinter:
    """Writes ``[name] line`` to one stream, one whole line at a time."""

    def __init__(self, stream: TextIO | None = None, color: bool | None = None) -> None:
        self._stream = stream if stream is not None else sys.stdout
        self._color = want_color(self._stream, color)
        self._lock = threading.Lock()
        self._colors: dict[str, str] = {STACK: "1"}

    def _prefix(self, name: str) -> str:
        if not self._color:
            return f"[{name}]"
        code = self._colors.setdefault(name, _PALETTE[(len(self._colors) - 1) % len(_PALETTE)])
        return f"\x1b[{code}m[{name}]{_RESET}"

    def emit(self, name: str, line: str) -> None:
        """Write one line under ``name``'s prefix."""
        with self._lock:
            self._stream.write(f"{self._prefix(name)} {line}\n")
            self._stream.flush()


class PrinterHandler(logging.Handler):
    """Routes the stack's own log records through the printer under the ``[stack]`` prefix."""

    def __init__(self, printer: PrefixedPrinter) -> None:
        super().__init__()
        self._printer = printer

    def emit(self, record: logging.LogRecord) -> None:
        """Print one record."""
        try:
            message = self.format(record)
            level = "" if record.levelno == logging.INFO else f"{record.levelname}: "
            self._printer.emit(STACK, level + message)
        except Exception:  # a log line must never take the stack down
            self.handleError(record)
