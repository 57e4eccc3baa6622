"""A service's periodic status: its staleness counters published as ``ServiceStatus`` every interval."""

from __future__ import annotations

import logging
import threading
from types import TracebackType

from shared.bus.client import Bus
from shared.contracts import topics
from shared.contracts.assets import ServiceStatus
from shared.staleness import Staleness

logger = logging.getLogger(__name__)


class StatusReporter:
    """Publishes the counts of ``staleness`` for the bus's service instance every ``interval_s``, and once more
    on stop (so the last counts are not lost)."""

    def __init__(self, bus: Bus, staleness: Staleness, interval_s: float | None = None) -> None:
        self.bus = bus
        self.staleness = staleness
        self.interval_s = bus.settings.status_interval_s if interval_s is None else interval_s
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def status(self) -> ServiceStatus:
        """The status message as the counters stand now."""
        counts = self.staleness.counts()
        return ServiceStatus(
            service=self.bus.service,
            instance=self.bus.instance,
            processed=counts.processed,
            dropped_stale=counts.dropped_stale,
            lag_s=None if counts.lag_s is None else min(counts.lag_s, 1e7),
            budget_s=counts.budget_s,
            interval_s=self.interval_s,
        )

    def publish(self) -> None:
        """Publish the status now (an error is logged: the next period tries again)."""
        try:
            self.bus.publish(topics.service_status(self.bus.service, self.bus.instance), self.status())
        except Exception:
            logger.exception("service status of %s/%s not published", self.bus.service, self.bus.instance)

    def start(self) -> StatusReporter:
        """Publish from a thread of its own until :meth:`stop`."""
        if self._thread is None:
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="service-status", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread and publish the final counts."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None
        self.publish()

    def _run(self) -> None:
        while not self._stop.wait(self.interval_s):
            self.publish()

    def __enter__(self) -> StatusReporter:
        return self.start()

    def __exit__(self, _t: type[BaseException] | None, _e: BaseException | None, _tb: TracebackType | None) -> None:
        self.stop()
