"""Per-uid rate limit: at most one message per uid per interval; the newest one held back goes out later."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable


class Throttle:
    """``offer`` says whether a message may go now, else holds it (the newest per uid); ``due`` releases them."""

    def __init__(self, min_interval_s: float, clock: Callable[[], float] = time.monotonic) -> None:
        self.min_interval_s = min_interval_s
        self._clock = clock
        self._sent: dict[str, float] = {}
        self._held: dict[str, bytes] = {}
        self._lock = threading.Lock()

    def offer(self, uid: str, xml: bytes, *, force: bool = False) -> bytes | None:
        """``xml`` when it may be sent now (counted as sent), else None: it replaces the uid's held message."""
        if self.min_interval_s <= 0:
            return xml
        now = self._clock()
        with self._lock:
            last = self._sent.get(uid)
            if force or last is None or now - last >= self.min_interval_s:
                self._sent[uid] = now
                self._held.pop(uid, None)
                return xml
            self._held[uid] = xml
            return None

    def due(self) -> list[bytes]:
        """Held messages whose uid's interval has passed (counted as sent now); forgets uids that are idle."""
        now = self._clock()
        out: list[bytes] = []
        with self._lock:
            for uid, last in list(self._sent.items()):
                if now - last < self.min_interval_s:
                    continue
                held = self._held.pop(uid, None)
                if held is None:
                    del self._sent[uid]  # a new message of this uid would be sent at once anyway
                else:
                    self._sent[uid] = now
                    out.append(held)
        return out

    @property
    def held(self) -> int:
        """Messages waiting for their uid's interval."""
        with self._lock:
            return len(self._held)
