"""Supervised child processes: prefixed output, restart with bounded backoff, ordered clean shutdown."""

from __future__ import annotations

import contextlib
import logging
import os
import shlex
import signal
import subprocess
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from services.stack.logs import PrefixedPrinter

logger = logging.getLogger(__name__)

SERVER_TIER = 0
SERVICE_TIER = 1


class ChildFailed(RuntimeError):
    """A child that exited or never became ready while the stack was starting."""


@dataclass(frozen=True, slots=True)
class ChildSpec:
    """How to run one child. ``tier`` orders shutdown (higher first); lines containing ``quiet`` are not shown."""

    name: str
    argv: list[str]
    env: dict[str, str]
    cwd: Path | None = None
    restart: bool = True
    tier: int = SERVICE_TIER
    availability: str | None = None
    quiet: str | None = None


@dataclass(frozen=True, slots=True)
class Backoff:
    """Restart delay ``initial * factor**(failures-1)``, never above ``maximum``."""

    initial_s: float = 0.5
    maximum_s: float = 10.0
    factor: float = 2.0

    def delay(self, failures: int) -> float:
        """Delay before restarting after the ``failures``-th consecutive crash (1-based)."""
        return min(self.maximum_s, self.initial_s * self.factor ** max(0, failures - 1))


def command_line(argv: list[str], limit: int = 160) -> str:
    """A one-line, shortened rendering of a command for the log."""
    text = shlex.join(argv).replace("\n", "\\n")
    return text if len(text) <= limit else text[: limit - 3] + "..."


def describe_exit(returncode: int) -> str:
    """``exit code 3`` or ``signal SIGKILL``."""
    if returncode < 0:
        try:
            return f"signal {signal.Signals(-returncode).name}"
        except ValueError:
            return f"signal {-returncode}"
    return f"exit code {returncode}"


@dataclass
class Child:
    """One supervised process and its restart state."""

    spec: ChildSpec
    printer: PrefixedPrinter
    process: subprocess.Popen[bytes] | None = None
    started_at: float = 0.0
    failures: int = 0
    restarts: int = 0
    restart_at: float | None = None
    finished: bool = False
    tail: deque[str] = field(default_factory=lambda: deque(maxlen=40))
    _pump: threading.Thread | None = None

    @property
    def name(self) -> str:
        """The child's name (its log prefix)."""
        return self.spec.name

    @property
    def pid(self) -> int | None:
        """Process id of the running process, if any."""
        return self.process.pid if self.process is not None and self.process.poll() is None else None

    def start(self) -> None:
        """Start the process in its own session, so signals reach its whole process group."""
        self.process = subprocess.Popen(
            self.spec.argv,
            cwd=self.spec.cwd,
            env=self.spec.env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.started_at = time.monotonic()
        assert self.process.stdout is not None
        self._pump = threading.Thread(
            target=self._read, args=(self.process.stdout,), name=f"log-{self.name}", daemon=True
        )
        self._pump.start()

    def _read(self, stream: IO[bytes]) -> None:
        with stream:
            for raw in iter(stream.readline, b""):
                line = raw.decode("utf-8", errors="replace").rstrip("\r\n")
                self.tail.append(line)
                if self.spec.quiet is None or self.spec.quiet not in line:
                    self.printer.emit(self.name, line)

    def returncode(self) -> int | None:
        """The exit status once the process has ended, else None."""
        return None if self.process is None else self.process.poll()

    def signal_group(self, sig: signal.Signals) -> None:
        """Send ``sig`` to the child's process group (the child and anything it started)."""
        if self.process is None:
            return
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.process.pid, sig)

    def join_output(self, timeout_s: float = 2.0) -> None:
        """Wait until the child's output has been printed."""
        if self._pump is not None:
            self._pump.join(timeout_s)

    def last_output(self) -> str:
        """The child's last lines of output, for error messages."""
        return "\n".join(self.tail) or "(no output)"


class Supervisor:
    """Starts children, restarts the ones that exit, and stops them all in tier order."""

    def __init__(
        self,
        printer: PrefixedPrinter,
        *,
        backoff: Backoff | None = None,
        stable_after_s: float = 30.0,
        grace_s: float = 5.0,
        poll_s: float = 0.1,
    ) -> None:
        self.printer = printer
        self.backoff = backoff or Backoff()
        self.stable_after_s = stable_after_s
        self.grace_s = grace_s
        self.poll_s = poll_s
        self.children: list[Child] = []
        self._stop = threading.Event()
        self._lock = threading.Lock()

    def start(self, spec: ChildSpec) -> Child:
        """Start a child and supervise it from now on."""
        child = Child(spec, self.printer)
        child.start()
        logger.info(
            "started %s (pid %d): %s", spec.name, child.process.pid if child.process else -1, command_line(spec.argv)
        )
        with self._lock:
            self.children.append(child)
        return child

    def wait_ready(self, child: Child, ready: Callable[[], bool], timeout_s: float) -> None:
        """Block until ``ready()`` is true; raise :class:`ChildFailed` if the child exits or time runs out."""
        deadline = time.monotonic() + timeout_s
        while not ready():
            rc = child.returncode()
            if rc is not None:
                child.join_output()
                raise ChildFailed(f"{child.name} exited with {describe_exit(rc)}:\n{child.last_output()}")
            if time.monotonic() > deadline or self._stop.is_set():
                raise ChildFailed(f"{child.name} not ready after {timeout_s:.0f} s:\n{child.last_output()}")
            time.sleep(0.05)

    def forget(self, child: Child) -> None:
        """Stop supervising ``child`` (after it failed to start and was stopped)."""
        with self._lock:
            if child in self.children:
                self.children.remove(child)

    def step(self, now: float) -> None:
        """Notice exits, schedule restarts with backoff, and restart children whose delay is over."""
        with self._lock:
            children = list(self.children)
        for child in children:
            if child.finished or self._stop.is_set():
                continue
            rc = child.returncode()
            if rc is not None and child.restart_at is None:
                child.signal_group(signal.SIGKILL)
                child.join_output(0.5)
                if not child.spec.restart:
                    child.finished = True
                    logger.warning("%s exited with %s; not restarted", child.name, describe_exit(rc))
                    continue
                if now - child.started_at >= self.stable_after_s:
                    child.failures = 0
                child.failures += 1
                delay = self.backoff.delay(child.failures)
                child.restart_at = now + delay
                logger.warning("%s exited with %s; restart in %.1f s", child.name, describe_exit(rc), delay)
            elif child.restart_at is not None and now >= child.restart_at:
                child.restart_at = None
                child.restarts += 1
                child.start()
                logger.info(
                    "restarted %s (pid %d, restart %d)",
                    child.name,
                    child.process.pid if child.process else -1,
                    child.restarts,
                )

    def run(self, on_tick: Callable[[float], None] | None = None) -> None:
        """Supervise until :meth:`request_stop`; ``on_tick`` runs on every poll (health checks)."""
        while not self._stop.is_set():
            now = time.monotonic()
            self.step(now)
            if on_tick is not None:
                on_tick(now)
            self._stop.wait(self.poll_s)

    def request_stop(self) -> None:
        """Make :meth:`run` return; safe to call from a signal handler."""
        self._stop.set()

    @property
    def stopping(self) -> bool:
        """Whether a stop was requested."""
        return self._stop.is_set()

    def shutdown(self) -> None:
        """SIGTERM each tier (services before servers), wait, SIGKILL stragglers and their groups."""
        self._stop.set()
        with self._lock:
            children = list(self.children)
        for tier in sorted({c.spec.tier for c in children}, reverse=True):
            self._stop_tier([c for c in children if c.spec.tier == tier])

    def _stop_tier(self, children: list[Child]) -> None:
        running = [c for c in children if c.returncode() is None and c.process is not None]
        for child in running:
            logger.info("stopping %s (pid %d)", child.name, child.process.pid if child.process else -1)
            child.signal_group(signal.SIGTERM)
        deadline = time.monotonic() + self.grace_s
        for child in running:
            assert child.process is not None
            try:
                child.process.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                logger.warning("%s ignored SIGTERM for %.1f s; killing it", child.name, self.grace_s)
                child.signal_group(signal.SIGKILL)
                child.process.wait()
        for child in running:
            child.signal_group(signal.SIGKILL)
        for child in children:
            child.join_output()
