"""Asset queries: plain functions over the store."""

from __future__ import annotations

from datetime import datetime, timedelta
from typing import Any

from services.backend.api.assets.models import AssetItem, ServiceItem, ServiceStatusItem, ServiceStatusList
from services.backend.http import formats
from services.backend.store import assets, service_status
from services.backend.store.database import Db
from services.backend.store.query import Window
from shared.contracts.telemetry import Telemetry

_ASSET_FIELDS = frozenset(AssetItem.model_fields)


def _item(doc: dict[str, Any]) -> AssetItem:
    fields = {k: v for k, v in doc.items() if k in _ASSET_FIELDS}
    fields["asset"] = doc["_id"]
    return AssetItem.model_validate(fields)


def list_assets(*, db: Db, names: list[str] | None) -> list[AssetItem]:
    """Every asset (or the named ones)."""
    return [_item(d) for d in assets.list_assets(db, names=names)]


def get_asset(*, db: Db, name: str) -> AssetItem | None:
    """One asset."""
    doc = assets.get_asset(db, name=name)
    return None if doc is None else _item(doc)


def telemetry_track(*, db: Db, asset: str, window: Window, limit: int) -> tuple[list[Telemetry], str | None]:
    """A page of the asset's downsampled telemetry."""
    docs, after = assets.telemetry_page(db, asset=asset, window=window, limit=limit)
    return [telemetry_sample(d) for d in docs], after


def telemetry_sample(doc: dict[str, Any]) -> Telemetry:
    """A stored telemetry-track document as the contract model."""
    fields = {k: v for k, v in doc.items() if k not in ("_id", "sk", "seq", "stored_at", "message_id")}
    fields["id"] = doc["message_id"]
    return Telemetry.model_validate(fields)


def list_services(*, db: Db) -> list[ServiceItem]:
    """Every service instance's latest availability."""
    return [
        ServiceItem.model_validate({k: d[k] for k in ServiceItem.model_fields if k in d})
        for d in assets.list_services(db)
    ]


CURRENT_INTERVALS = 3
"""A status is current while no more than this many of its intervals have passed."""


def service_statuses(*, db: Db, now: datetime) -> ServiceStatusList:
    """Every service instance's latest counters; dropped summed, lag the largest of the current ones."""
    items = []
    for doc in service_status.list_statuses(db):
        fresh = doc["timestamp"] >= now - timedelta(seconds=CURRENT_INTERVALS * doc["interval_s"])
        fields = {k: doc[k] for k in ServiceStatusItem.model_fields if k in doc}
        items.append(ServiceStatusItem.model_validate({**fields, "current": fresh}))
    lags = [i.lag_s for i in items if i.current and i.lag_s is not None]
    return ServiceStatusList(
        items=items, dropped_stale=sum(i.dropped_stale for i in items), lag_s=max(lags) if lags else None
    )


def asset_feature(item: AssetItem) -> dict[str, Any]:
    """An asset as a GeoJSON Feature at its newest position (null geometry before any telemetry)."""
    geometry = None
    if item.telemetry is not None:
        p = item.telemetry.position
        geometry = formats.point(p.lon, p.lat, p.alt_m)
    return formats.feature(item.asset, geometry, item.model_dump(mode="json"))


def telemetry_feature(sample: Telemetry) -> dict[str, Any]:
    """A telemetry sample as a GeoJSON Point Feature."""
    p = sample.position
    return formats.feature(sample.id, formats.point(p.lon, p.lat, p.alt_m), sample.model_dump(mode="json"))
