"""HTTP routes of the assets domain."""

from __future__ import annotations

from flask import Response

from services.backend.api.assets import service
from services.backend.api.assets.models import (
    AssetFormatQuery,
    AssetItem,
    AssetList,
    AssetQuery,
    ServiceList,
    ServiceStatusList,
    TelemetryPage,
    TelemetryQuery,
)
from services.backend.api.common import not_found
from services.backend.http import formats
from services.backend.http.context import ctx
from services.backend.http.routing import Api
from services.backend.security.principals import Role
from shared.contracts.base import utc_now

api = Api("assets", "assets", "/api/v1")
_GEO = ("application/json", formats.GEOJSON)


@api.route(
    "GET",
    "/assets",
    summary="List assets: status and newest pose",
    role=Role.VIEWER,
    query=AssetQuery,
    response=AssetList,
    media=_GEO,
)
def list_assets(query: AssetQuery) -> AssetList | Response:
    """JSON, or GeoJSON points at each asset's newest position."""
    items = service.list_assets(db=ctx().store.db, names=query.asset)
    if formats.wanted(query.format, ("json", "geojson")) == "geojson":
        return formats.feature_collection([service.asset_feature(i) for i in items], None)
    return AssetList(items=items)


@api.route(
    "GET",
    "/assets/<asset>",
    summary="One asset",
    role=Role.VIEWER,
    query=AssetFormatQuery,
    response=AssetItem,
    media=_GEO,
)
def get_asset(asset: str, query: AssetFormatQuery) -> AssetItem | Response:
    """JSON, or a GeoJSON Feature."""
    item = service.get_asset(db=ctx().store.db, name=asset)
    if item is None:
        raise not_found("asset", asset)
    if formats.wanted(query.format, ("json", "geojson")) == "geojson":
        return formats.geojson(service.asset_feature(item))
    return item


@api.route(
    "GET",
    "/assets/<asset>/telemetry",
    summary="An asset's downsampled telemetry track",
    role=Role.VIEWER,
    query=TelemetryQuery,
    response=TelemetryPage,
    media=_GEO,
)
def telemetry(asset: str, query: TelemetryQuery) -> TelemetryPage | Response:
    """Time range and cursor pagination over the track."""
    items, after = service.telemetry_track(db=ctx().store.db, asset=asset, window=query.window(), limit=query.limit)
    if formats.wanted(query.format, ("json", "geojson")) == "geojson":
        return formats.feature_collection([service.telemetry_feature(s) for s in items], query.next_cursor(after))
    return TelemetryPage(items=items, next_cursor=query.next_cursor(after))


@api.route("GET", "/services", summary="Availability of every service instance", role=Role.VIEWER, response=ServiceList)
def list_services() -> ServiceList:
    """From their retained availability messages."""
    return ServiceList(items=service.list_services(db=ctx().store.db))


@api.route(
    "GET",
    "/services/status",
    summary="Counters of every service instance: handled, dropped as stale (older than its budget), lag",
    role=Role.VIEWER,
    response=ServiceStatusList,
)
def service_statuses() -> ServiceStatusList:
    """From their periodic status messages."""
    return service.service_statuses(db=ctx().store.db, now=utc_now())
