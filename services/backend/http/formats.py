"""Output formats besides JSON: GeoJSON (RFC 7946) on request, CSV exports; content negotiation."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

from flask import Response, request

from services.backend.http.errors import ApiError

GEOJSON = "application/geo+json"
CSV = "text/csv"
_BY_MEDIA = {"application/json": "json", GEOJSON: "geojson", CSV: "csv"}


def wanted(explicit: str | None, allowed: Sequence[str]) -> str:
    """The format asked for: ``?format=`` first, else the Accept header (JSON when it prefers nothing else)."""
    if explicit is None:
        media = [m for m, f in _BY_MEDIA.items() if f in allowed]
        explicit = _BY_MEDIA[request.accept_mimetypes.best_match(media, default="application/json") or media[0]]
    if explicit not in allowed:
        raise ApiError(400, "invalid_format", f"format must be one of {', '.join(allowed)}")
    return explicit


def point(lon: float, lat: float, alt: float | None = None) -> dict[str, Any]:
    """A GeoJSON Point."""
    coords = [lon, lat] if alt is None else [lon, lat, alt]
    return {"type": "Point", "coordinates": coords}


def line(points: Iterable[tuple[float, float, float | None]]) -> dict[str, Any]:
    """A GeoJSON LineString from (lon, lat, alt) points."""
    return {"type": "LineString", "coordinates": [[p[0], p[1]] if p[2] is None else list(p) for p in points]}


def feature(ident: str, geometry: dict[str, Any] | None, properties: dict[str, Any]) -> dict[str, Any]:
    """A GeoJSON Feature."""
    return {"type": "Feature", "id": ident, "geometry": geometry, "properties": properties}


def feature_collection(features: list[dict[str, Any]], next_cursor: str | None) -> Response:
    """A FeatureCollection response; ``next_cursor`` rides along as a foreign member."""
    body = {"type": "FeatureCollection", "features": features, "next_cursor": next_cursor}
    return Response(json.dumps(body, separators=(",", ":")), mimetype=GEOJSON)


def geojson(item: dict[str, Any]) -> Response:
    """One Feature as a response."""
    return Response(json.dumps(item, separators=(",", ":")), mimetype=GEOJSON)


def _flat(prefix: str, value: Any, out: dict[str, Any]) -> None:
    if isinstance(value, dict):
        for key, inner in value.items():
            _flat(f"{prefix}.{key}" if prefix else key, inner, out)
    elif isinstance(value, list):
        out[prefix] = json.dumps(value, separators=(",", ":"))
    else:
        out[prefix] = value


def flatten(row: dict[str, Any]) -> dict[str, Any]:
    """Nested objects as dotted columns (``position.lat``); lists as JSON text."""
    out: dict[str, Any] = {}
    _flat("", row, out)
    return out


def _safe(value: Any) -> Any:
    """Neutralise spreadsheet formulas in text cells (CSV injection)."""
    if isinstance(value, str) and value[:1] in ("=", "+", "-", "@", "\t", "\r"):
        return "'" + value
    return value


def csv_response(columns: Sequence[str], rows: Iterable[dict[str, Any]], filename: str) -> Response:
    """Stream rows as CSV with a header line."""

    def generate() -> Iterator[str]:
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=list(columns), extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _safe(v) for k, v in row.items()})
            if buffer.tell() > 64 * 1024:
                yield buffer.getvalue()
                buffer.seek(0)
                buffer.truncate()
        yield buffer.getvalue()

    response = Response(generate(), mimetype=CSV)
    response.headers["Content-Disposition"] = f'attachment; filename="{filename}"'
    return response
