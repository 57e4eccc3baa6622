"""Asset status: built from the cameras and the pose buffer, published on change and periodically.

Each asset ingest owns has its own broker connection whose presence is the asset's status: the retained
online status on every (re)connect, an offline one as its last will and on a clean stop.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from services.ingest.alignment import PoseBuffer
from services.ingest.assets import AssetConfig
from services.ingest.pipeline import CameraPipeline
from shared.bus.presence import Presence
from shared.contracts import topics
from shared.contracts.assets import AssetStatus, Availability

logger = logging.getLogger(__name__)

PublishStatus = Callable[[AssetStatus], object]


class AssetReporter:
    """The status of one asset."""

    def __init__(self, cfg: AssetConfig, pipelines: list[CameraPipeline], poses: PoseBuffer | None) -> None:
        self.cfg = cfg
        self.pipelines = pipelines
        self.poses = poses
        self._lock = threading.Lock()
        self._last_key: str | None = None
        self._last_sent = 0.0

    def status(self, state: Availability = Availability.ONLINE, reason: str | None = None) -> AssetStatus:
        """The asset's status now."""
        newest = self.poses.newest if self.poses is not None else None
        return AssetStatus(
            asset=self.cfg.name,
            kind=self.cfg.kind,
            state=state,
            cameras=[p.info() for p in self.pipelines],
            last_telemetry=newest.sample_time if newest is not None else None,
            reason=reason,
        )

    def presence(self) -> Presence:
        """Online status on connect, offline as the last will."""
        return Presence(
            topics.asset_status(self.cfg.name),
            self.status,
            lambda: self.status(Availability.OFFLINE, "ingest lost the connection or stopped"),
        )

    def maybe_publish(self, publish: PublishStatus, every_s: float) -> bool:
        """Publish when the cameras' states changed, or ``every_s`` after the last one; returns whether it did."""
        status = self.status()
        key = status.model_dump_json(
            include={
                "state": True,
                "cameras": {"__all__": {"camera", "stream", "detail", "whep_url", "width", "height", "recording"}},
            }
        )
        now = time.monotonic()
        with self._lock:
            due = key != self._last_key or now - self._last_sent >= every_s
            if not due:
                return False
            self._last_key, self._last_sent = key, now
        publish(status)
        return True
