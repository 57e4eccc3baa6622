"""Imports (features become zones, through the same path as a zone drawn by hand, or a reference layer) and exports."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from datetime import datetime
from typing import Any

from pydantic import ValidationError

from services.backend.api.overlays.models import ImportQuery, ImportResult, ReferenceLayer, Skipped
from services.backend.api.tracks import service as tracks_service
from services.backend.api.tracks.models import TrackQuery
from services.backend.api.zones import service as zones_service
from services.backend.api.zones.models import Zone, ZoneCreate
from services.backend.http.context import BackendContext
from services.backend.http.errors import ApiError
from services.backend.overlays.features import Feature, OverlayError, Parsed, polygons
from services.backend.overlays.geojson import feature_dict, write_geojson
from services.backend.overlays.kml import write_kml
from services.backend.store import object_events, overlays
from services.backend.store.database import Db
from services.backend.store.keys import sort_key
from services.backend.store.query import Window
from shared.contracts.base import new_id, utc_now

logger = logging.getLogger(__name__)

EXPORT_MAX = 10_000
"""Most objects, and most tracks, in one export (the newest)."""
PAGE = 1000
TRACK_POINTS = 20_000
RULES = ("classes", "on_entry", "dwell_s", "max_speed_mps", "severity")
_TRUE = {"true", "1", "yes"}
_FALSE = {"false", "0", "no"}


def overlay_error(exc: OverlayError) -> ApiError:
    """A file that cannot be imported: 400 with every problem found."""
    return ApiError(400, "invalid_overlay", exc.message[:500], details=exc.problems or None)


def _rule(name: str, value: Any) -> Any:
    """A zone rule from a KML ExtendedData string or a GeoJSON property."""
    if not isinstance(value, str):
        return value
    text = value.strip()
    if name == "classes":
        return [c.strip() for c in text.split(",") if c.strip()]
    if name == "on_entry" and text.lower() in _TRUE | _FALSE:
        return text.lower() in _TRUE
    return text or None


def _zone_body(f: Feature, ring: list[list[list[float]]], query: ImportQuery, name: str) -> ZoneCreate:
    defaults = query.model_dump(include=set(RULES), exclude_none=True, mode="json")
    own = {k: _rule(k, f.properties[k]) for k in RULES if f.properties.get(k) not in (None, "")}
    return ZoneCreate.model_validate(
        {**defaults, **own, "name": name, "geometry": {"type": "Polygon", "coordinates": ring}}
    )


def import_zones(*, context: BackendContext, parsed: Parsed, query: ImportQuery, user: str) -> ImportResult:
    """Every polygon of the file becomes a zone (all checked before any is stored); other geometries are skipped."""
    bodies: list[ZoneCreate] = []
    skipped = [Skipped.model_validate(s) for s in parsed.skipped]
    problems: list[dict[str, Any]] = []
    for i, f in enumerate(parsed.features):
        parts = polygons(f.geometry)
        if not parts:
            skipped.append(Skipped(feature=i, name=f.name, error=f"a {f.geometry['type']} is not an area"))
            continue
        for k, ring in enumerate(parts):
            base = f"{query.name} {f.name}" if query.name else f.name
            name = (base if len(parts) == 1 else f"{base} ({k + 1})")[:100]
            try:
                bodies.append(_zone_body(f, ring, query, name))
            except ValidationError as exc:
                where = "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors())
                problems.append({"feature": i, "name": f.name, "error": where[:300]})
    if problems:
        raise ApiError(400, "invalid_overlay", f"{len(problems)} features cannot be zones", details=problems[:50])
    if not bodies:
        raise ApiError(400, "invalid_overlay", "the file holds no polygons to make zones of")
    made = [zones_service.create(context=context, body=b, user=user) for b in bodies]
    logger.info("%s imported %d zones", user, len(made))
    return ImportResult(target="zones", zones=made, layer=None, skipped=skipped)


def _bounds(features: list[dict[str, Any]]) -> tuple[float, float, float, float]:
    lons: list[float] = []
    lats: list[float] = []

    def visit(node: Any) -> None:
        if node and isinstance(node[0], (int, float)):
            lons.append(float(node[0]))
            lats.append(float(node[1]))
            return
        for child in node:
            visit(child)

    def geometry(g: dict[str, Any]) -> None:
        for part in g["geometries"] if g["type"] == "GeometryCollection" else ():
            geometry(part)
        if g["type"] != "GeometryCollection":
            visit(g["coordinates"])

    for f in features:
        geometry(f["geometry"])
    return (min(lons), min(lats), max(lons), max(lats))


def layer(doc: dict[str, Any]) -> ReferenceLayer:
    """A stored reference layer's summary."""
    fields = {k: doc[k] for k in ReferenceLayer.model_fields if k in doc and k != "id"}
    return ReferenceLayer.model_validate({**fields, "id": doc["_id"]})


def import_layer(*, db: Db, parsed: Parsed, query: ImportQuery, source: str, user: str) -> ImportResult:
    """The file's features as a reference layer."""
    features = [feature_dict("reference", f) for f in parsed.features]
    now = utc_now()
    ident = new_id()
    doc = {
        "_id": ident,
        "name": query.name or "imported layer",
        "source_format": source,
        "feature_count": len(features),
        "bounds": list(_bounds(features)),
        "created_by": user,
        "created_at": now.isoformat(),
        "created_key": sort_key(now, ident),
        "features": features,
    }
    overlays.insert(db, doc)
    logger.info("%s imported reference layer %s (%d features)", user, ident, len(features))
    skipped = [Skipped.model_validate(s) for s in parsed.skipped]
    return ImportResult(target="layer", zones=[], layer=layer(doc), skipped=skipped)


def _paged(fetch: Any, where: dict[str, Any], window: Window, limit: int = EXPORT_MAX) -> Iterator[Any]:
    """Items of a ``find_page``-like function across pages, newest first, at most ``limit``."""
    seen = 0
    after: str | None = None
    while seen < limit:
        page_window = Window(window.start, window.end, after, True)
        docs, after = fetch(where=where, window=page_window, limit=min(PAGE, limit - seen))
        yield from docs
        seen += len(docs)
        if after is None or not docs:
            return


def _time(value: Any) -> datetime | None:
    if value is None or isinstance(value, datetime):
        return value
    return datetime.fromisoformat(str(value))


def object_features(db: Db, window: Window) -> list[Feature]:
    """Objects last seen in the window: a point at the newest position each."""
    out: list[Feature] = []
    for doc in _paged(lambda **kw: object_events.find_page(db, **kw), {}, window):
        e = object_events.to_event(doc)
        p = e.position
        props = {
            "event_id": e.event_id,
            "object_id": e.object_id,
            "label": e.label.value,
            "asset": e.asset,
            "camera": e.camera,
            "best_score": e.best_score,
            "fixes": e.fixes,
            "ce90_m": e.ce90_m,
            "speed_mps": e.speed_mps,
            "heading_deg": e.heading_deg,
            "first_seen": e.first_seen.isoformat(),
            "last_seen": e.last_seen.isoformat(),
            "zones": ",".join(e.zones),
        }
        geometry = {"type": "Point", "coordinates": [p.lon, p.lat, p.alt_m]}
        out.append(Feature(f"{e.label.value} {e.object_id}", geometry, props, e.event_id, e.first_seen, e.last_seen))
    return out


def track_features(db: Db, window: Window) -> list[Feature]:
    """Tracks last seen in the window: their trajectory (or newest position)."""
    query = TrackQuery(limit=PAGE)
    items = list(
        _paged(lambda where, **kw: tracks_service.list_tracks(db=db, query=query, window=kw["window"]), {}, window)
    )
    paths = tracks_service.trajectories(db=db, track_ids=[t.track_id for t in items], limit=TRACK_POINTS)
    out: list[Feature] = []
    for t in items:
        geo = tracks_service.feature(t, paths.get(t.track_id, []))
        if geo["geometry"] is None:
            continue
        props = {k: v for k, v in geo["properties"].items() if not isinstance(v, dict)}
        label = t.label.value if t.label else "track"
        out.append(
            Feature(f"{label} track {t.track_id}", geo["geometry"], props, t.track_id, t.first_seen, t.last_seen)
        )
    return out


def zone_features(zones: list[Zone]) -> list[Feature]:
    """Zones with their rules as properties (read back by an import as zones)."""
    out: list[Feature] = []
    for z in zones:
        props: dict[str, Any] = {
            "severity": z.severity.value,
            "classes": ",".join(c.value for c in z.classes),
            "on_entry": z.on_entry,
            "dwell_s": z.dwell_s,
            "max_speed_mps": z.max_speed_mps,
            "created_by": z.created_by,
            "version": z.version,
        }
        out.append(Feature(z.name, z.geometry.model_dump(mode="json"), props, z.id))
    return out


def export(*, db: Db, window: Window, include: list[str], fmt: str) -> bytes:
    """The chosen kinds as one KML document (a folder each) or one GeoJSON FeatureCollection."""
    groups: list[tuple[str, str, list[Feature]]] = []
    if "objects" in include:
        groups.append(("object", "Objects", object_features(db, window)))
    if "tracks" in include:
        groups.append(("track", "Tracks", track_features(db, window)))
    if "zones" in include:
        groups.append(("zone", "Zones", zone_features(zones_service.list_zones(db=db))))
    if fmt == "kml":
        return write_kml("INUS export", groups)
    return write_geojson([(kind, items) for kind, _, items in groups])
