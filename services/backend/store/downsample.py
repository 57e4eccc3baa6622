"""Remembers the last time bucket written per key, so downsampled series write one document per bucket."""

from __future__ import annotations

import threading
from collections import OrderedDict


class Downsampler:
    """``admit(key, bucket)`` is true once per (key, bucket) seen in order; bounded to ``size`` keys."""

    def __init__(self, size: int = 10_000) -> None:
        self._last: OrderedDict[str, int] = OrderedDict()
        self._size = size
        self._lock = threading.Lock()

    def admit(self, key: str, bucket: int) -> bool:
        """Whether ``bucket`` is newer than the last admitted bucket of ``key`` (and remember it)."""
        with self._lock:
            last = self._last.get(key)
            if last is not None and bucket <= last:
                return False
            self._last[key] = bucket
            self._last.move_to_end(key)
            if len(self._last) > self._size:
                self._last.popitem(last=False)
            return True
