"""HTTP routes of the zones domain."""

from __future__ import annotations

from services.backend.api.common import not_found
from services.backend.api.zones import service
from services.backend.api.zones.models import Zone, ZoneCreate, ZoneHistory, ZonePage, ZoneUpdate
from services.backend.http.auth import current
from services.backend.http.context import ctx
from services.backend.http.routing import Api
from services.backend.security.principals import Role
from services.backend.store import zones

api = Api("zones", "zones", "/api/v1/zones")


@api.route("GET", "", summary="List zones", role=Role.VIEWER, response=ZonePage)
def list_zones() -> ZonePage:
    """Every zone, oldest first."""
    return ZonePage(items=service.list_zones(db=ctx().store.db))


@api.route("POST", "", summary="Create a zone", role=Role.OFFICER, body=ZoneCreate, response=Zone, status=201)
def create_zone(body: ZoneCreate) -> Zone:
    """A GeoJSON Polygon with its alert rules; audited."""
    return service.create(context=ctx(), body=body, user=current().username)


@api.route("GET", "/<zone_id>", summary="One zone", role=Role.VIEWER, response=Zone)
def get_zone(zone_id: str) -> Zone:
    """The zone as stored."""
    doc = zones.get(ctx().store.db, zone_id=zone_id)
    if doc is None:
        raise not_found("zone", zone_id)
    return service.zone(doc)


@api.route("PATCH", "/<zone_id>", summary="Change a zone", role=Role.OFFICER, body=ZoneUpdate, response=Zone)
def update_zone(zone_id: str, body: ZoneUpdate) -> Zone:
    """Fields left out stay; audited."""
    return service.update(context=ctx(), zone_id=zone_id, body=body, user=current().username)


@api.route("DELETE", "/<zone_id>", summary="Delete a zone", role=Role.OFFICER, status=204)
def delete_zone(zone_id: str) -> None:
    """Audited; its alerts stay."""
    service.delete(context=ctx(), zone_id=zone_id, user=current().username)


@api.route("GET", "/<zone_id>/history", summary="A zone's audit trail", role=Role.VIEWER, response=ZoneHistory)
def zone_history(zone_id: str) -> ZoneHistory:
    """Who created, changed and deleted it, and when."""
    return ZoneHistory(items=service.history(db=ctx().store.db, zone_id=zone_id))
