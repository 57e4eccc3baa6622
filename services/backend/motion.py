"""Speed and heading of a track from its two latest fixes, when localization did not give them."""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from datetime import datetime

EARTH_RADIUS_M = 6_371_008.8
MAX_GAP_S = 60.0


def speed_heading(
    prev: tuple[datetime, float, float], cur: tuple[datetime, float, float]
) -> tuple[float | None, float | None]:
    """(m/s, degrees from true north) between two (time, lat, lon) fixes; (None, None) if not computable."""
    dt = (cur[0] - prev[0]).total_seconds()
    if dt <= 0 or dt > MAX_GAP_S:
        return None, None
    lat0 = math.radians(prev[1])
    north = math.radians(cur[1] - prev[1]) * EARTH_RADIUS_M
    dlon = (cur[2] - prev[2] + 540.0) % 360.0 - 180.0
    east = math.radians(dlon) * EARTH_RADIUS_M * math.cos(lat0)
    distance = math.hypot(north, east)
    speed = min(distance / dt, 200.0)
    heading = math.degrees(math.atan2(east, north)) % 360.0 if distance > 0 else None
    return speed, heading


class MotionTracker:
    """Remembers each track's latest fix (bounded) to derive speed and heading of the next one."""

    def __init__(self, size: int = 10_000) -> None:
        self._last: OrderedDict[str, tuple[datetime, float, float]] = OrderedDict()
        self._size = size
        self._lock = threading.Lock()

    def observe(
        self, track_id: str, fix: tuple[datetime, float, float], given: tuple[float | None, float | None]
    ) -> tuple[float | None, float | None]:
        """The fix's (speed, heading): the given values where present, else derived from the previous fix."""
        with self._lock:
            prev = self._last.get(track_id)
            if prev is None or fix[0] > prev[0]:
                self._last[track_id] = fix
                self._last.move_to_end(track_id)
                if len(self._last) > self._size:
                    self._last.popitem(last=False)
        derived = speed_heading(prev, fix) if prev is not None else (None, None)
        speed = given[0] if given[0] is not None else derived[0]
        heading = given[1] if given[1] is not None else derived[1]
        return speed, heading
