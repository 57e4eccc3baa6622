"""Collects deliveries with their acknowledgements; one writer thread stores them in batches, then acks."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from services.backend.metrics import Metrics
from shared.bus import Delivery, TransientError

logger = logging.getLogger(__name__)

Ack = Callable[[], None]


@dataclass(frozen=True, slots=True)
class _Item:
    delivery: Delivery
    ack: Ack


class Batcher:
    """``put`` queues a delivery; the writer takes up to ``max_batch``, waits ``wait_s`` for a batch to fill,
    calls ``write`` (retried with backoff while it raises :class:`TransientError`) and only then acks.

    ``put`` blocks while ``max_pending`` deliveries wait, so a stalled database holds the broker back
    instead of filling memory.
    """

    def __init__(
        self,
        write: Callable[[list[Delivery]], None],
        metrics: Metrics,
        *,
        max_batch: int,
        wait_s: float,
        max_pending: int,
    ) -> None:
        self._write = write
        self._metrics = metrics
        self._max_batch = max_batch
        self._wait_s = wait_s
        self._max_pending = max(max_pending, max_batch)
        self._items: list[_Item] = []
        self._queued = 0
        self._finished = 0
        self._cond = threading.Condition()
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._run, name="backend-ingest", daemon=True)
        self._thread.start()

    def put(self, delivery: Delivery, ack: Ack) -> None:
        """Queue one delivery and the callback that acknowledges it to the broker."""
        with self._cond:
            while len(self._items) >= self._max_pending and not self._stopping.is_set():
                self._cond.wait(0.5)
            self._items.append(_Item(delivery, ack))
            self._queued += 1
            self._metrics.pending.set(len(self._items))
            self._cond.notify_all()

    def __len__(self) -> int:
        return len(self._items)

    def drain(self, timeout: float) -> bool:
        """Wait until everything queued so far has been written (or given up at stop); whether it was in time."""
        deadline = time.monotonic() + timeout
        with self._cond:
            target = self._queued
            while self._finished < target and not self._stopping.is_set():
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(min(left, 0.5))
            return self._finished >= target

    def stop(self, timeout: float = 5.0) -> None:
        """Stop after the batch in hand; what is still queued stays unacknowledged (the broker redelivers)."""
        self._stopping.set()
        with self._cond:
            self._cond.notify_all()
        self._thread.join(timeout)

    def _take(self) -> list[_Item]:
        with self._cond:
            while not self._items and not self._stopping.is_set():
                self._cond.wait(0.5)
            if self._stopping.is_set():
                return []
            deadline = time.monotonic() + self._wait_s
            while len(self._items) < self._max_batch and not self._stopping.is_set():
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(left)
            batch, self._items = self._items[: self._max_batch], self._items[self._max_batch :]
            self._metrics.pending.set(len(self._items))
            self._cond.notify_all()
            return batch

    def _run(self) -> None:
        while not self._stopping.is_set():
            batch = self._take()
            if batch and self._store(batch):
                for item in batch:
                    item.ack()
            if batch:
                with self._cond:
                    self._finished += len(batch)
                    self._cond.notify_all()

    def _store(self, batch: list[_Item]) -> bool:
        delay = 0.05
        while True:
            try:
                self._write([item.delivery for item in batch])
                return True
            except TransientError as exc:
                self._metrics.store_retries.inc()
                logger.warning("batch of %d not stored yet (%s); retrying in %.2fs", len(batch), exc, delay)
                if self._stopping.wait(delay):
                    return False
                delay = min(delay * 2, 5.0)
            except Exception:
                logger.exception("batch of %d could not be stored; it stays unacknowledged", len(batch))
                if self._stopping.wait(delay):
                    return False
                delay = min(delay * 2, 5.0)
