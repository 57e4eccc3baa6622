"""Wiring of the usv_fusion service: LiDAR scans in, paired by time, fused; obstacle reports out."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

import numpy as np

from services.usv_fusion.config import FusionSettings
from services.usv_fusion.matcher import OnnxMatcher
from services.usv_fusion.pairing import ScanPairer, ScanPairing
from services.usv_fusion.pipeline import FusionPipeline
from services.usv_fusion.preprocess import CorruptScan, check_points
from services.usv_fusion.report import to_report
from services.usv_fusion.scan import View
from services.usv_fusion.targets import Matcher
from shared.bus import Bus, Delivery
from shared.contracts import topics
from shared.contracts.topics import Filters
from shared.contracts.usv import LidarScanHeader, ObstacleReport
from shared.staleness import Staleness

logger = logging.getLogger(__name__)

SERVICE = "usv_fusion"
Outbox = list[tuple[str, ObstacleReport]]


class FusionService:
    """The service's handler: each scan is checked, paired, and every completed pair fused into a report."""

    def __init__(
        self, settings: FusionSettings, matcher: Matcher | None = None, *, wall: Callable[[], float] = time.time
    ) -> None:
        self.settings = settings
        self.matcher = matcher if matcher is not None else OnnxMatcher(settings.model_path, threads=settings.threads)
        self.pipeline = FusionPipeline(settings.pipeline, self.matcher)
        self.pairer = ScanPairer(settings.groups, settings.pair_tolerance_s, settings.max_pending)
        self.counters = {
            "scans": 0,
            "rejected_scans": 0,
            "dropped_stale": 0,
            "other_usv_scans": 0,
            "pairs": 0,
            "failed_pairs": 0,
            "reports": 0,
        }
        self._lock = threading.Lock()
        self.staleness = Staleness(settings.staleness_budget_s, wall)

    def _count(self, name: str) -> None:
        with self._lock:
            self.counters[name] += 1

    def handle_scan(self, header: LidarScanHeader, points: np.ndarray) -> Outbox:
        """Offer one scan; returns the report of the pair it completes, if any.

        Raises :class:`CorruptScan` (after counting it) for a scan without points or with NaN/inf values,
        so that the bus dead-letters it; a scan of a USV in no group is ignored, and one captured longer ago
        than the staleness budget is counted and dropped.
        """
        self._count("scans")
        if not self.staleness.admit(header.capture_time):
            self._count("dropped_stale")
            return []
        if self.settings.group_of(header.asset) is None:
            self._count("other_usv_scans")
            return []
        try:
            check_points(points)
        except CorruptScan as exc:
            self._count("rejected_scans")
            logger.warning("scan %s #%d of %s refused: %s", header.sensor, header.seq, header.asset, exc)
            raise
        pairing = self.pairer.add(View(header, points))
        if pairing is None:
            return []
        return self.fuse(pairing)

    def fuse(self, pairing: ScanPairing) -> Outbox:
        """Fuse one pair of scans into an obstacle report."""
        self._count("pairs")
        start = time.perf_counter()
        try:
            result = self.pipeline.run(pairing.views)
        except (CorruptScan, ValueError) as exc:
            self._count("failed_pairs")
            logger.warning("pair of group %s not fused: %s", pairing.group, exc)
            return []
        elapsed = (time.perf_counter() - start) * 1000.0
        capture = min(v.header.capture_time for v in pairing.views)
        report = to_report(result, pairing.group, capture, elapsed)
        self._count("reports")
        return [(topics.obstacles(pairing.group), report)]


def subscribe(service: FusionService, bus: Bus) -> None:
    """Route the bus's LiDAR scans to the service and publish its reports."""

    def on_scan(delivery: Delivery) -> None:
        assert isinstance(delivery.message, LidarScanHeader) and isinstance(delivery.data, np.ndarray)
        for topic, report in service.handle_scan(delivery.message, delivery.data):
            bus.publish(topic, report)

    handler: Callable[[Delivery], None] = on_scan
    bus.subscribe(Filters.LIDAR_SCANS, handler)
