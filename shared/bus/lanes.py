"""Worker lanes that run handlers off the network thread: one reliable, one lossy per binary stream."""

from __future__ import annotations

import collections
import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass

logger = logging.getLogger(__name__)


Handlers = tuple[tuple[Callable[..., None], bool], ...]
"""Each handler of a message, and whether it acknowledges later itself (deferred)."""


@dataclass(slots=True)
class Inbound:
    """A raw message waiting for its handlers (not frozen: built once per message on the network thread, and a
    frozen dataclass's ``__init__`` sets each field through ``object.__setattr__``)."""

    topic: str
    payload: bytes
    qos: int
    mid: int
    retained: bool
    generation: int
    received_at: float
    handlers: Handlers


class Lane:
    """A queue drained by one daemon thread.

    A lossy lane keeps at most ``maxlen`` items and drops the oldest when a new one arrives
    (counted in ``dropped``); a reliable lane (``maxlen`` None) never drops: its length is bounded
    by the broker's receive maximum, because QoS 1 messages are acknowledged only once handled.

    The thread takes up to ``batch`` queued items at a time, works them one by one, then calls
    ``done`` (the reliable lane's acknowledgements leave there, one write per batch). A lossy lane
    takes one at a time, so that what waits in it can still be dropped for newer items.
    """

    def __init__(
        self,
        name: str,
        work: Callable[[Inbound], None],
        maxlen: int | None = None,
        *,
        batch: int = 1,
        done: Callable[[], object] | None = None,
    ) -> None:
        self.name = name
        self.dropped = 0
        self._work = work
        self._done = done
        self._batch = batch
        self._items: collections.deque[Inbound] = collections.deque()
        self._maxlen = maxlen
        self._cond = threading.Condition()
        self._stopping = False
        self._thread = threading.Thread(target=self._run, name=f"bus-{name}", daemon=True)
        self._thread.start()

    def put(self, item: Inbound) -> None:
        """Queue an item, dropping the oldest one first when a lossy lane is full."""
        with self._cond:
            if self._maxlen is not None and len(self._items) >= self._maxlen:
                self._items.popleft()
                self.dropped += 1
            self._items.append(item)
            self._cond.notify()

    def __len__(self) -> int:
        return len(self._items)

    def stop(self, timeout: float) -> None:
        """Stop after the item in hand; items still queued, or taken but not worked, are left (the broker
        redelivers QoS 1)."""
        with self._cond:
            self._stopping = True
            self._cond.notify_all()
        self._thread.join(timeout)

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._items and not self._stopping:
                    self._cond.wait()
                if self._stopping:
                    return
                taken = [self._items.popleft() for _ in range(min(self._batch, len(self._items)))]
            for item in taken:
                if self._stopping:
                    break
                try:
                    self._work(item)
                except Exception:  # a lane must outlive any bug in a handler
                    logger.exception("lane %s: unexpected error handling %s", self.name, item.topic)
            if self._done is not None:
                try:
                    self._done()
                except Exception:
                    logger.exception("lane %s: finishing a batch failed", self.name)
