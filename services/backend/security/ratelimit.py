"""Sliding-window counters that refuse login attempts beyond a limit per key (user name, address)."""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable


class SlidingWindow:
    """At most ``limit`` events per ``window_s`` for each key; keys with no recent events are forgotten."""

    def __init__(self, limit: int, window_s: float, clock: Callable[[], float] = time.monotonic) -> None:
        self.limit = limit
        self.window_s = window_s
        self._clock = clock
        self._events: dict[str, deque[float]] = {}
        self._lock = threading.Lock()

    def _recent(self, key: str, now: float) -> deque[float]:
        events = self._events.setdefault(key, deque())
        while events and events[0] <= now - self.window_s:
            events.popleft()
        return events

    def retry_after(self, key: str) -> float:
        """0 when another event is allowed for ``key`` now, else the seconds until one is."""
        with self._lock:
            now = self._clock()
            events = self._recent(key, now)
            if len(events) < self.limit:
                if not events:
                    self._events.pop(key, None)
                return 0.0
            return max(0.0, events[0] + self.window_s - now)

    def add(self, key: str) -> None:
        """Record one event for ``key``."""
        with self._lock:
            now = self._clock()
            self._recent(key, now).append(now)
            if len(self._events) > 100_000:
                self._events = {k: v for k, v in self._events.items() if v and v[-1] > now - self.window_s}

    def clear(self, key: str) -> None:
        """Forget ``key``'s events (after a successful login)."""
        with self._lock:
            self._events.pop(key, None)
