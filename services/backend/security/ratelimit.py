"""Exponential back-off after repeated failed logins, per key (a user name and address, or an address)."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Hashable
from dataclasses import dataclass

MAX_EXPONENT = 60
"""Waits stop doubling here (the cap ``max_s`` is reached long before; this only keeps the power finite)."""


@dataclass(slots=True)
class _Failures:
    count: int
    until: float
    """When the current back-off ends (the last failure's time while there is none)."""


class Backoff:
    """The first ``free`` failures of a key cost nothing; each one after waits twice as long, ``base_s`` to ``max_s``.

    Only failures count: a success clears its key, and a refused attempt (still waiting) adds nothing. A key
    is forgotten ``forget_s`` after its back-off ends with no new failure, so waiting out one back-off
    does not reset the count: an attacker who keeps failing keeps waiting ``max_s`` per guess.
    """

    def __init__(
        self,
        free: int,
        base_s: float,
        max_s: float,
        forget_s: float,
        clock: Callable[[], float] = time.monotonic,
        max_keys: int = 100_000,
    ) -> None:
        self.free = free
        self.base_s = base_s
        self.max_s = max_s
        self.forget_s = forget_s
        self.max_keys = max_keys
        self._clock = clock
        self._keys: dict[Hashable, _Failures] = {}
        self._lock = threading.Lock()

    def _current(self, key: Hashable, now: float) -> _Failures | None:
        found = self._keys.get(key)
        if found is not None and now > found.until + self.forget_s:
            del self._keys[key]
            return None
        return found

    def retry_after(self, key: Hashable) -> float:
        """0 when ``key`` may try now, else the seconds until it may."""
        with self._lock:
            now = self._clock()
            found = self._current(key, now)
            if found is None or found.count < self.free:
                return 0.0
            return max(0.0, found.until - now)

    def fail(self, key: Hashable) -> None:
        """Record one failure of ``key`` (starting or lengthening its back-off)."""
        with self._lock:
            now = self._clock()
            found = self._current(key, now) or _Failures(0, now)
            found.count += 1
            found.until = now
            if found.count >= self.free:
                exponent = min(found.count - self.free, MAX_EXPONENT)
                found.until = now + min(self.max_s, self.base_s * 2.0**exponent)
            self._keys[key] = found
            if len(self._keys) > self.max_keys:
                self._keys = {k: f for k, f in self._keys.items() if now <= f.until + self.forget_s}

    def __len__(self) -> int:
        """Keys remembered (forgotten ones are pruned once there are more than ``max_keys``)."""
        with self._lock:
            return len(self._keys)

    def clear(self, key: Hashable) -> None:
        """Forget ``key``'s failures (after a successful login)."""
        with self._lock:
            self._keys.pop(key, None)
