"""Pairing the two USVs' scans of a group by capture time, within a tolerance."""

from __future__ import annotations

import logging
import threading
from collections import deque
from dataclasses import dataclass

from services.usv_fusion.scan import View

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ScanPairing:
    """Two scans of one group taken close enough in time, in the group's USV order."""

    group: str
    views: tuple[View, View]

    @property
    def skew_s(self) -> float:
        """Capture-time difference of the two scans (s)."""
        a, b = (v.header.capture_time for v in self.views)
        return abs((a - b).total_seconds())


class ScanPairer:
    """Keeps each USV's latest scans and pairs a new scan with its partner's nearest one in capture time.

    Scans of one USV are assumed to arrive in capture order: once a scan is paired, the partner's older
    scans can no longer pair and are dropped (counted as unpaired). At most ``max_pending`` scans wait per USV.
    """

    def __init__(self, groups: dict[str, tuple[str, str]], tolerance_s: float, max_pending: int) -> None:
        self.groups = groups
        self.tolerance_s = tolerance_s
        self.max_pending = max_pending
        self._membership = {usv: (group, pair) for group, pair in groups.items() for usv in pair}
        self._pending: dict[str, deque[View]] = {usv: deque() for usv in self._membership}
        self._lock = threading.Lock()
        self.paired = 0
        self.unpaired = 0

    def add(self, view: View) -> ScanPairing | None:
        """Offer a scan; returns the pair it completes, if any."""
        member = self._membership.get(view.usv)
        if member is None:
            raise KeyError(f"{view.usv!r} is in no USV group")
        group, pair = member
        partner = pair[1] if pair[0] == view.usv else pair[0]
        with self._lock:
            waiting = self._pending[partner]
            best = None
            best_dt = self.tolerance_s
            for k, other in enumerate(waiting):
                dt = abs((other.header.capture_time - view.header.capture_time).total_seconds())
                if dt <= best_dt:
                    best, best_dt = k, dt
            if best is None:
                own = self._pending[view.usv]
                own.append(view)
                if len(own) > self.max_pending:
                    own.popleft()
                    self.unpaired += 1
                return None
            match = waiting[best]
            for _ in range(best + 1):
                waiting.popleft()
            self.unpaired += best
            self.paired += 1
        views = (view, match) if pair[0] == view.usv else (match, view)
        return ScanPairing(group, views)
