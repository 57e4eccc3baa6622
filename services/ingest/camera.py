"""A camera's capture thread: open, read, report the stream state, and retry with backoff on failure.

States (``StreamState``): STARTING until the first frame, OK while frames come, STALLED when none came for
``stall_timeout_s`` (a read is hanging), RETRYING after a failure while waiting to open again (delays double
from ``retry_min_s`` to ``retry_max_s``), FAILED when a file ended without looping or ``give_up_after``
attempts in a row failed. Nothing a source does ends the service: every error becomes a state and a detail.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from services.ingest.sources import DecodeError, Grab, SourceEnded, SourceError, VideoSource
from shared.contracts.assets import StreamState

logger = logging.getLogger(__name__)

OnGrab = Callable[[Grab], None]


@dataclass(frozen=True, slots=True)
class RetryPolicy:
    """How a camera retries and when it counts as stalled."""

    retry_min_s: float = 1.0
    retry_max_s: float = 30.0
    give_up_after: int | None = None
    stall_timeout_s: float = 5.0

    def delay(self, attempt: int) -> float:
        """Delay before attempt ``attempt`` + 1 (attempt >= 1)."""
        return float(min(self.retry_min_s * 2 ** (attempt - 1), self.retry_max_s))


@dataclass(frozen=True, slots=True)
class StreamStatus:
    """A snapshot of a camera's stream."""

    state: StreamState
    detail: str | None
    frames: int
    decode_errors: int
    attempts: int


class CameraWorker:
    """Runs one source on its own thread, handing every frame to ``on_grab``."""

    def __init__(
        self,
        name: str,
        source: VideoSource,
        on_grab: OnGrab,
        policy: RetryPolicy,
        *,
        on_change: Callable[[], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.name = name
        self.source = source
        self.policy = policy
        self._on_grab = on_grab
        self._on_change = on_change
        self._clock = clock
        self._lock = threading.Lock()
        self._state = StreamState.STARTING
        self._detail: str | None = None
        self._frames = 0
        self._decode_errors = 0
        self._attempts = 0
        self._last_frame = clock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"capture-{name}", daemon=True)

    def start(self) -> None:
        """Start capturing."""
        self._thread.start()

    def request_stop(self) -> None:
        """Ask the thread to stop and wake a blocked read (returns at once)."""
        self._stop.set()
        self.source.wake()

    def stop(self, timeout: float = 3.0) -> None:
        """Stop after the read in hand (a hanging stream read is left to its own timeout)."""
        self.request_stop()
        if self._thread.is_alive():
            self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        """Whether the capture thread still runs."""
        return self._thread.is_alive()

    def status(self) -> StreamStatus:
        """The stream's state now (OK turns STALLED when frames stopped coming)."""
        with self._lock:
            state, detail = self._state, self._detail
            if state is StreamState.OK and self._clock() - self._last_frame > self.policy.stall_timeout_s:
                waited = self._clock() - self._last_frame
                state, detail = StreamState.STALLED, f"no frame for {waited:.0f} s from {self.source.description}"
            return StreamStatus(state, detail, self._frames, self._decode_errors, self._attempts)

    def _set(self, state: StreamState, detail: str | None) -> None:
        with self._lock:
            changed = (state, detail) != (self._state, self._detail)
            self._state, self._detail = state, detail
        if changed:
            level = logging.INFO if state in (StreamState.OK, StreamState.STARTING) else logging.WARNING
            logger.log(level, "%s: stream %s%s", self.name, state.value, f": {detail}" if detail else "")
            if self._on_change is not None:
                self._on_change()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.source.open()
                self._read_until_failure()
            except SourceEnded as exc:
                self._set(StreamState.FAILED, str(exc)[:500])
                break
            except SourceError as exc:
                if self._stop.is_set() or not self._retry(str(exc)):
                    break
            except Exception as exc:  # an unexpected error in a source or a frame handler: retry, never die
                logger.exception("%s: capture failed", self.name)
                if not self._retry(f"{type(exc).__name__}: {exc}"):
                    break
            finally:
                self.source.close()

    def _read_until_failure(self) -> None:
        while not self._stop.is_set():
            try:
                grab = self.source.read()
            except DecodeError as exc:
                with self._lock:
                    self._decode_errors += 1
                    self._detail = str(exc)[:500]
                continue
            with self._lock:
                self._frames += 1
                self._attempts = 0
                self._last_frame = self._clock()
                first = self._state is not StreamState.OK
            if first:
                self._set(StreamState.OK, None)
            self._on_grab(grab)

    def _retry(self, reason: str) -> bool:
        """Report the failure and wait before the next attempt; False when giving up (or stopping)."""
        with self._lock:
            self._attempts += 1
            attempts = self._attempts
        limit = self.policy.give_up_after
        if limit is not None and attempts >= limit:
            self._set(StreamState.FAILED, f"{reason} (gave up after {attempts} attempts)"[:500])
            return False
        delay = self.policy.delay(attempts)
        self._set(StreamState.RETRYING, f"{reason}; attempt {attempts + 1} in {delay:.0f} s"[:500])
        return not self._stop.wait(delay)
