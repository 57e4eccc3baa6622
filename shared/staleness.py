"""A stage's staleness budget: work captured longer ago than the budget is dropped (and counted), not done late.

Every stage after capture holds one :class:`Staleness`; its handler asks :meth:`Staleness.admit` with the
capture time of the message before doing the work, and returns at once (so that the bus acknowledges the
message and a backlog at the broker drains) when the answer is no. The counts go out in the service's
periodic ``ServiceStatus`` (``shared.bus.status``).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from pydantic import Field

MAX_BUDGET_S = 3600.0


def budget_field(default_s: float, what: str) -> Any:
    """A typed, validated settings field for a stage's budget: more than 0 s, at most an hour."""
    return Field(
        default=default_s,
        gt=0,
        le=MAX_BUDGET_S,
        title=f"Staleness budget: drop {what} captured longer ago than this (s)",
    )


@dataclass(frozen=True, slots=True)
class StageCounts:
    """What a stage did with its input since it started."""

    processed: int
    dropped_stale: int
    lag_s: float | None
    """Capture-to-handling lag of the last message admitted (s); None before the first."""
    budget_s: float


class Staleness:
    """The budget of one stage and its counters (thread-safe)."""

    def __init__(self, budget_s: float, clock: Callable[[], float] = time.time) -> None:
        if not 0 < budget_s <= MAX_BUDGET_S:
            raise ValueError(f"a staleness budget is in (0, {MAX_BUDGET_S:g}] s, not {budget_s}")
        self.budget_s = budget_s
        self._clock = clock
        self._lock = threading.Lock()
        self._processed = 0
        self._dropped = 0
        self._lag_s: float | None = None

    def age_s(self, capture_time: datetime) -> float:
        """Seconds since ``capture_time`` (an aware datetime) by this stage's clock."""
        return self._clock() - capture_time.timestamp()

    def admit(self, capture_time: datetime) -> bool:
        """True (counted as processed) when the work is within budget; False (counted as dropped) otherwise."""
        age = self.age_s(capture_time)
        with self._lock:
            if age > self.budget_s:
                self._dropped += 1
                return False
            self._processed += 1
            self._lag_s = max(age, 0.0)
            return True

    def counts(self) -> StageCounts:
        """A snapshot of the counters."""
        with self._lock:
            return StageCounts(self._processed, self._dropped, self._lag_s, self.budget_s)
