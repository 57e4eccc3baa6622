"""HTTP routes of the base layers: the list and the XYZ tiles (cached by the browser, validated by ETag)."""

from __future__ import annotations

from flask import Response, request

from services.backend.api.basemaps.models import Basemap, BasemapPage, BasemapProblem
from services.backend.api.common import not_found
from services.backend.basemaps.catalogue import Entry
from services.backend.basemaps.tiles import MAX_ZOOM
from services.backend.http.context import ctx
from services.backend.http.errors import ApiError
from services.backend.http.routing import Api
from services.backend.security.principals import Role

api = Api("basemaps", "basemaps", "/api/v1/basemaps")
TILE_MEDIA = ("image/png", "image/jpeg", "image/webp", "application/vnd.mapbox-vector-tile")
TILE_MAX_AGE_S = 3600


def _model(entry: Entry) -> Basemap:
    info = entry.source.info
    return Basemap(
        id=entry.ident,
        name=info.name,
        kind=info.kind,
        source=info.source,
        tile_format=info.tile_format,
        min_zoom=info.min_zoom,
        max_zoom=info.max_zoom,
        bounds=info.bounds,
        attribution=info.attribution,
        vector_layers=list(info.vector_layers),
        tiles=f"{api.prefix}/{entry.ident}/{{z}}/{{x}}/{{y}}",
        version=entry.version,
    )


@api.route("GET", "", summary="List the offline base layers", role=Role.VIEWER, response=BasemapPage)
def list_basemaps() -> BasemapPage:
    """Tile sets of the base-layer folders, and the files found there that cannot be served (with why)."""
    entries, problems = ctx().basemaps.entries()
    return BasemapPage(
        items=[_model(e) for e in entries], problems=[BasemapProblem(file=p.file, error=p.error) for p in problems]
    )


@api.route("GET", "/<layer_id>", summary="One offline base layer", role=Role.VIEWER, response=Basemap)
def get_basemap(layer_id: str) -> Basemap:
    """Its description and tile URL template."""
    entry = ctx().basemaps.get(layer_id)
    if entry is None:
        raise not_found("base layer", layer_id)
    return _model(entry)


@api.route(
    "GET",
    "/<layer_id>/<int:z>/<int:x>/<int:y>",
    summary="One tile (204 where the layer has none)",
    role=Role.VIEWER,
    media=TILE_MEDIA,
)
def get_tile(layer_id: str, z: int, x: int, y: int) -> Response:
    """The stored tile bytes (vector tiles keep their gzip encoding); 204 outside the layer's tiles."""
    if z > MAX_ZOOM or x >= 1 << z or y >= 1 << z:
        raise ApiError(400, "invalid_request", f"no tile {z}/{x}/{y}: x and y must be below 2**z, z at most {MAX_ZOOM}")
    entry = ctx().basemaps.get(layer_id)
    if entry is None:
        raise not_found("base layer", layer_id)
    info = entry.source.info
    tile = entry.source.tile(z, x, y) if info.min_zoom <= z <= info.max_zoom else None
    if tile is None:
        response = Response(status=204)
    else:
        response = Response(tile.data, mimetype=tile.media_type)
        if tile.encoding:
            response.headers["Content-Encoding"] = tile.encoding
    response.headers["Cache-Control"] = f"private, max-age={TILE_MAX_AGE_S}"
    response.set_etag(f"{entry.ident}.{entry.version}.{z}.{x}.{y}")
    response.make_conditional(request)
    return response
