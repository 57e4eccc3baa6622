"""HTTP routes of the overlays domain: import a file, list and delete reference layers, export a time window."""

from __future__ import annotations

from flask import Response

from services.backend.api.common import not_found
from services.backend.api.overlays import service
from services.backend.api.overlays.models import ExportQuery, ImportQuery, ImportResult, ReferenceLayerPage
from services.backend.http import formats
from services.backend.http.auth import current
from services.backend.http.context import ctx
from services.backend.http.routing import Api, Upload
from services.backend.overlays.features import OverlayError
from services.backend.overlays.reader import KML_MEDIA, UPLOAD_MEDIA, read_overlay, sniff
from services.backend.security.principals import Role
from services.backend.store import overlays
from services.backend.store.query import Window
from shared.contracts.base import utc_now

api = Api("overlays", "overlays", "/api/v1/overlays")
_SOURCE = {KML_MEDIA: "kml", "application/vnd.google-earth.kmz": "kmz"}


@api.route(
    "POST",
    "/import",
    summary="Import a KML, KMZ or GeoJSON file as zones or a reference layer",
    role=Role.OFFICER,
    query=ImportQuery,
    response=ImportResult,
    status=201,
    upload=UPLOAD_MEDIA,
)
def import_overlay(query: ImportQuery, upload: Upload) -> ImportResult:
    """The file is the raw body. Every geometry is checked first: one bad feature refuses the file (400, listed).

    As zones, each polygon becomes a zone exactly as if drawn by hand (audited, alerting at once); its KML
    ExtendedData or GeoJSON properties ``severity``, ``classes``, ``on_entry``, ``dwell_s``, ``max_speed_mps``
    win over the query's defaults. As a layer, every feature is kept for display only.
    """
    try:
        parsed = read_overlay(upload.data, upload.media_type)
    except OverlayError as exc:
        raise service.overlay_error(exc) from exc
    context = ctx()
    user = current().username
    if query.target == "zones":
        return service.import_zones(context=context, parsed=parsed, query=query, user=user)
    source = _SOURCE.get(upload.media_type) or sniff(upload.data) or "geojson"
    return service.import_layer(db=context.store.db, parsed=parsed, query=query, source=source, user=user)


@api.route("GET", "", summary="List reference layers", role=Role.VIEWER, response=ReferenceLayerPage)
def list_layers() -> ReferenceLayerPage:
    """Every imported reference layer, without its features."""
    return ReferenceLayerPage(items=[service.layer(d) for d in overlays.summaries(ctx().store.db)])


@api.route(
    "GET",
    "/export",
    summary="Export objects, tracks and zones as KML or GeoJSON",
    role=Role.VIEWER,
    query=ExportQuery,
    media=(KML_MEDIA, formats.GEOJSON),
)
def export_overlay(query: ExportQuery) -> Response:
    """Objects (their newest position) and tracks (their trajectory) last seen in [start, end), and every zone.

    KML: a folder per kind, each placemark with a TimeSpan and its fields as ExtendedData; GeoJSON: one
    FeatureCollection whose features say their ``kind``. At most the newest 10,000 objects and 10,000 tracks.
    """
    window = Window(query.start, query.end, None, True)
    body = service.export(db=ctx().store.db, window=window, include=list(query.include), fmt=query.format)
    stamp = utc_now().strftime("%Y%m%dT%H%M%SZ")
    media = KML_MEDIA if query.format == "kml" else formats.GEOJSON
    response = Response(body, mimetype=media)
    response.headers["Content-Disposition"] = f'attachment; filename="inus-export-{stamp}.{query.format}"'
    return response


@api.route("GET", "/<overlay_id>", summary="A reference layer's features", role=Role.VIEWER, media=(formats.GEOJSON,))
def get_layer(overlay_id: str) -> Response:
    """A GeoJSON FeatureCollection."""
    doc = overlays.get(ctx().store.db, overlay_id=overlay_id)
    if doc is None:
        raise not_found("reference layer", overlay_id)
    return formats.feature_collection(doc["features"], None)


@api.route("DELETE", "/<overlay_id>", summary="Delete a reference layer", role=Role.OFFICER, status=204)
def delete_layer(overlay_id: str) -> None:
    """Gone for every workstation on its next refresh."""
    if not overlays.delete(ctx().store.db, overlay_id=overlay_id):
        raise not_found("reference layer", overlay_id)
