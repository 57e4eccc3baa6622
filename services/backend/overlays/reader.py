"""Which reader a file goes to: its media type, else its first bytes."""

from __future__ import annotations

from collections.abc import Callable

from services.backend.overlays.features import OverlayError, Parsed, validated
from services.backend.overlays.geojson import read_geojson
from services.backend.overlays.kml import read_kml, read_kmz

KML_MEDIA = "application/vnd.google-earth.kml+xml"
KMZ_MEDIA = "application/vnd.google-earth.kmz"
GEOJSON_MEDIA = "application/geo+json"
UPLOAD_MEDIA = (KML_MEDIA, KMZ_MEDIA, GEOJSON_MEDIA, "application/json", "application/octet-stream")
_BY_MEDIA = {KML_MEDIA: "kml", KMZ_MEDIA: "kmz", GEOJSON_MEDIA: "geojson", "application/json": "geojson"}
READERS: dict[str, Callable[[bytes], Parsed]] = {"kml": read_kml, "kmz": read_kmz, "geojson": read_geojson}


def sniff(data: bytes) -> str | None:
    """kmz (a zip), geojson (a JSON object) or kml (XML) from the first bytes."""
    head = data[:64].lstrip(b"\xef\xbb\xbf \t\r\n")
    if data[:4] == b"PK\x03\x04":
        return "kmz"
    if head[:1] == b"{":
        return "geojson"
    if head[:1] == b"<":
        return "kml"
    return None


def read_overlay(data: bytes, media_type: str) -> Parsed:
    """The validated features of a KML, KMZ or GeoJSON file (OverlayError says what is wrong)."""
    if not data:
        raise OverlayError("the file is empty")
    kind = _BY_MEDIA.get(media_type) or sniff(data)
    if kind is None:
        raise OverlayError("not a KML, KMZ or GeoJSON file")
    parsed = READERS[kind](data)
    return Parsed(validated(parsed.features), parsed.skipped)
