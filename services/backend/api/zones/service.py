"""Zone changes: validate, store, audit (who, when, what) and announce on the live stream."""

from __future__ import annotations

import logging
from typing import Any, Literal

from services.backend.api.zones.models import Zone, ZoneChange, ZoneCreate, ZoneUpdate
from services.backend.http.context import BackendContext
from services.backend.http.errors import ApiError
from services.backend.store import zones
from services.backend.store.database import Db
from services.backend.store.keys import sort_key
from services.backend.store.sequence import allocate
from shared.contracts.base import new_id, utc_now

logger = logging.getLogger(__name__)

_ZONE_FIELDS = frozenset(Zone.model_fields) - {"id"}


def zone(doc: dict[str, Any]) -> Zone:
    """A stored zone as the API shows it."""
    return Zone.model_validate({**{k: v for k, v in doc.items() if k in _ZONE_FIELDS}, "id": doc["_id"]})


Action = Literal["created", "updated", "deleted"]


def _announce(context: BackendContext, action: Action, found: Zone, user: str) -> None:
    now = utc_now()
    entry = {
        "_id": new_id(),
        "seq": allocate(context.store.db, 1),
        "sk": sort_key(now, found.id),
        "zone_id": found.id,
        "action": action,
        "by": user,
        "at": now.isoformat(),
        "version": found.version,
        "zone": None if action == "deleted" else found.model_dump(mode="json"),
    }
    zones.log(context.store.db, entry)
    context.zones_changed()
    context.hub.wake()
    logger.info("%s %s zone %s (%s) version %d", user, action, found.id, found.name, found.version)


def create(*, context: BackendContext, body: ZoneCreate, user: str) -> Zone:
    """Store a new zone."""
    now = utc_now().isoformat()
    ident = new_id()
    fields = body.model_dump(mode="json")
    doc = {
        **fields,
        "_id": ident,
        "version": 1,
        "created_by": user,
        "created_at": now,
        "updated_by": user,
        "updated_at": now,
        "created_key": sort_key(utc_now(), ident),
    }
    zones.insert(context.store.db, doc)
    made = zone(doc)
    _announce(context, "created", made, user)
    return made


def update(*, context: BackendContext, zone_id: str, body: ZoneUpdate, user: str) -> Zone:
    """Apply the fields given; 404 when there is no such zone, 409 when it changed meanwhile."""
    db = context.store.db
    doc = zones.get(db, zone_id=zone_id)
    if doc is None:
        raise ApiError(404, "not_found", f"no zone {zone_id!r}"[:200])
    changes = body.model_dump(mode="json", exclude_unset=True)
    if any(changes.get(k, 0) is None for k in ("name", "geometry", "classes", "on_entry", "severity")):
        raise ApiError(400, "invalid_request", "name, geometry, classes, on_entry and severity cannot be null")
    new = {
        **doc,
        **changes,
        "version": int(doc["version"]) + 1,
        "updated_by": user,
        "updated_at": utc_now().isoformat(),
    }
    merged = zone(new)
    if not zones.replace(db, zone_id=zone_id, version=int(doc["version"]), doc=new):
        raise ApiError(409, "conflict", "the zone changed meanwhile; read it again")
    _announce(context, "updated", merged, user)
    return merged


def delete(*, context: BackendContext, zone_id: str, user: str) -> None:
    """Delete a zone; 404 when there is none."""
    doc = zones.get(context.store.db, zone_id=zone_id)
    if doc is None or not zones.delete(context.store.db, zone_id=zone_id):
        raise ApiError(404, "not_found", f"no zone {zone_id!r}"[:200])
    _announce(context, "deleted", zone(doc), user)


def list_zones(*, db: Db) -> list[Zone]:
    """Every zone."""
    return [zone(d) for d in zones.all_zones(db)]


def history(*, db: Db, zone_id: str) -> list[ZoneChange]:
    """A zone's audit trail."""
    fields = frozenset(ZoneChange.model_fields)
    docs = zones.history(db, zone_id=zone_id)
    return [ZoneChange.model_validate({k: v for k, v in d.items() if k in fields}) for d in docs]
