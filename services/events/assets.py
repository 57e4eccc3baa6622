"""The platform's own assets as CoT items: newest telemetry for the position, status for online or offline."""

from __future__ import annotations

from collections.abc import Callable
from datetime import datetime, timedelta

from services.events.codes import asset_type, telemetry_how
from services.events.config import EventsSettings
from services.events.cot import Cot, Motion, Outgoing, course_speed
from shared.contracts.assets import AssetStatus, Availability
from shared.contracts.base import utc_now
from shared.contracts.common import AltitudeReference
from shared.contracts.telemetry import Telemetry


def asset_uid(prefix: str, asset: str) -> str:
    """The CoT uid of an asset."""
    return f"{prefix}-asset-{asset}"


def _hae(sample: Telemetry) -> float | None:
    position = sample.position
    if position.alt_ref is AltitudeReference.ELLIPSOID:
        return position.alt_m
    if position.alt_ref is AltitudeReference.HOME and sample.home_alt_m is not None:
        return position.alt_m + sample.home_alt_m
    return None


def asset_cot(
    status: AssetStatus, sample: Telemetry, settings: EventsSettings, video_url: str | None, now: datetime
) -> Cot:
    """An asset at its newest position; offline, it is stale at once (``now``), so TAK greys it out."""
    online = status.state is Availability.ONLINE
    motion = None
    if sample.velocity is not None:
        motion = Motion(*course_speed(sample.velocity.north, sample.velocity.east))
    cameras = ", ".join(c.camera for c in status.cameras) or "none"
    remarks = f"{status.kind.value} {status.state.value}; cameras: {cameras}; telemetry {sample.source.value}"
    if not online and status.reason:
        remarks += f"; {status.reason}"
    start = sample.sample_time if online else now
    return Cot(
        uid=asset_uid(settings.uid_prefix, status.asset),
        type=asset_type(status.kind, settings.asset_affiliation),
        how=telemetry_how(sample.source),
        time=sample.timestamp if online else now,
        start=start,
        stale=start + timedelta(seconds=settings.asset_stale_s) if online else now,
        lat=sample.position.lat,
        lon=sample.position.lon,
        hae=_hae(sample),
        ce=None,
        le=None,
        callsign=status.asset,
        remarks=remarks,
        motion=motion if online else None,
        video_url=video_url,
    )


class AssetBook:
    """Newest status and telemetry of every asset; says what to send when either changes."""

    def __init__(self, settings: EventsSettings, now: Callable[[], datetime] = utc_now) -> None:
        self.settings = settings
        self._now = now
        self._status: dict[str, AssetStatus] = {}
        self._sample: dict[str, Telemetry] = {}

    def on_status(self, status: AssetStatus, video_url: str | None) -> list[Outgoing]:
        """A status: sent at once when the asset changed state (or is new), once its position is known."""
        before = self._status.get(status.asset)
        self._status[status.asset] = status
        sample = self._sample.get(status.asset)
        if sample is None:
            return []
        changed = before is None or before.state is not status.state
        return [Outgoing(asset_cot(status, sample, self.settings, video_url, self._now()), force=changed)]

    def on_telemetry(self, sample: Telemetry, video_url: str | None) -> list[Outgoing]:
        """A telemetry sample of an online asset whose status is known (an offline asset stays greyed out)."""
        newest = self._sample.get(sample.asset)
        if newest is not None and sample.sample_time < newest.sample_time:
            return []
        self._sample[sample.asset] = sample
        status = self._status.get(sample.asset)
        if status is None or status.state is not Availability.ONLINE:
            return []
        first = newest is None
        return [Outgoing(asset_cot(status, sample, self.settings, video_url, self._now()), force=first)]
