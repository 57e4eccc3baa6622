"""Sending again the QoS 1 messages the broker routed to no one, for a while after each (re)connect.

Mosquitto 2.0 keeps persistent sessions and their plain subscriptions across a restart, but not their
``$share/...`` subscriptions: until each member of a share group has reconnected and subscribed again, a
message for that group matches no subscription and is dropped. The broker says so in the PUBACK (MQTT v5
reason code 0x10, "no matching subscribers"). A publisher that sends such a message again, with backoff,
during a short window after its own connection came up, gets it to the group once a member is back.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

logger = logging.getLogger(__name__)

NO_MATCHING_SUBSCRIBERS = 0x10
FIRST_DELAY_S = 0.2
LONGEST_DELAY_S = 5.0
MAX_WAITING = 10_000
"""Most messages waiting to be sent again; beyond, the newest unrouted ones are given up (bounded memory)."""

Resend = Callable[[str, bytes], int]
"""Publishes (topic, payload) with QoS 1 and returns the new message id."""


def backoff(attempt: int) -> float:
    """Seconds before sending a message again after its ``attempt``-th send reached no one (0: the first)."""
    return float(min(FIRST_DELAY_S * 2**attempt, LONGEST_DELAY_S))


@dataclass(order=True, slots=True)
class _Due:
    at: float
    order: int
    topic: str = field(compare=False)
    payload: bytes = field(compare=False)
    attempt: int = field(compare=False)


class Unrouted:
    """Schedules a new send of each unrouted QoS 1 message until ``window_s`` after the last connect.

    A message routed to no one later than that is counted (``given_up``) and left: its topic has no
    subscriber. Messages sent again arrive after newer ones; consumers store by id, so a late copy of an
    already stored message changes nothing. ``window_s`` 0 turns this off.
    """

    def __init__(self, resend: Resend, window_s: float) -> None:
        self.window_s = window_s
        self.resent = 0
        self.given_up = 0
        self._resend = resend
        self._connected_at: float | None = None
        self._attempts: dict[int, int] = {}
        self._due: list[_Due] = []
        self._order = itertools.count()
        self._cond = threading.Condition()
        self._stopping = False
        self._thread: threading.Thread | None = None

    def connected(self) -> None:
        """A connection came up: the window opens again."""
        with self._cond:
            self._connected_at = time.monotonic()

    def acknowledged(self, mid: int, unrouted: tuple[str, bytes] | None) -> None:
        """A PUBACK arrived for ``mid``; ``unrouted`` is (topic, payload) when it reached no subscriber.

        The message is scheduled again when that happened inside the window.
        """
        if unrouted is None and not self._attempts:
            return  # the usual case, on every PUBACK: nothing was sent again, nothing to schedule
        with self._cond:
            attempt = self._attempts.pop(mid, 0)
            if unrouted is None:
                return
            topic, payload = unrouted
            now = time.monotonic()
            closed = self._connected_at is None or now >= self._connected_at + self.window_s
            if closed or self._stopping or len(self._due) >= MAX_WAITING:
                self.given_up += 1
                logger.debug("no subscriber for %s; not sent again", topic)
                return
            heapq.heappush(self._due, _Due(now + backoff(attempt), next(self._order), topic, payload, attempt + 1))
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name="bus-unrouted", daemon=True)
                self._thread.start()
            self._cond.notify()

    def pending(self) -> int:
        """Messages waiting to be sent again."""
        with self._cond:
            return len(self._due)

    def stop(self, timeout: float) -> None:
        """Send nothing more."""
        with self._cond:
            self._stopping = True
            self._due.clear()
            self._cond.notify_all()
            thread = self._thread
        if thread is not None:
            thread.join(timeout)

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._stopping and (not self._due or self._due[0].at > time.monotonic()):
                    self._cond.wait(None if not self._due else max(0.0, self._due[0].at - time.monotonic()))
                if self._stopping:
                    return
                item = heapq.heappop(self._due)
                self.resent += 1
            try:
                mid = self._resend(item.topic, item.payload)
            except Exception:  # the thread must outlive a failed send
                logger.exception("sending %s again failed", item.topic)
                continue
            with self._cond:
                # Its PUBACK may have come first; then this entry waits for the id's next use (bounded by 65535).
                self._attempts[mid] = item.attempt
