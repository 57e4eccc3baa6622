"""What every tile source gives: its description and the tiles themselves."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, Protocol

Kind = Literal["raster", "vector"]
SourceFormat = Literal["mbtiles", "pmtiles", "geotiff"]

MEDIA_TYPES = {
    "png": "image/png",
    "jpg": "image/jpeg",
    "webp": "image/webp",
    "avif": "image/avif",
    "pbf": "application/vnd.mapbox-vector-tile",
}
MAX_ZOOM = 24
MERCATOR_LAT = 85.05112878


class TileSourceError(ValueError):
    """A file that cannot serve tiles, with the reason an operator can act on."""


@dataclass(frozen=True, slots=True)
class Tile:
    """One tile as stored: its bytes, media type and content encoding (gzip for most vector tiles)."""

    data: bytes
    media_type: str
    encoding: str | None = None


@dataclass(frozen=True, slots=True)
class LayerInfo:
    """What the workstation needs to show a tile set."""

    name: str
    kind: Kind
    source: SourceFormat
    tile_format: str
    min_zoom: int
    max_zoom: int
    bounds: tuple[float, float, float, float]
    """west, south, east, north (degrees, WGS84)."""
    attribution: str = ""
    vector_layers: tuple[str, ...] = field(default_factory=tuple)


class TileSource(Protocol):
    """A readable tile set (thread-safe)."""

    info: LayerInfo

    def tile(self, z: int, x: int, y: int) -> Tile | None:
        """The tile at XYZ (y from the north), or None where the set has none."""
        ...

    def close(self) -> None:
        """Release files and connections."""
        ...


def sniff_format(data: bytes) -> str | None:
    """The tile format from a tile's first bytes (png, jpg, webp, pbf), or None."""
    if data.startswith(b"\x89PNG"):
        return "png"
    if data.startswith(b"\xff\xd8"):
        return "jpg"
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return "webp"
    if data.startswith(b"\x1f\x8b") or (data[:1] == b"\x1a"):
        return "pbf"
    return None


def kind_of(tile_format: str) -> Kind:
    """Vector for protobuf tiles, raster for images."""
    return "vector" if tile_format == "pbf" else "raster"


def clamp_bounds(bounds: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """Bounds inside the Web Mercator world, west <= east and south <= north; TileSourceError when empty."""
    west, south, east, north = (float(v) for v in bounds)
    if not all(math.isfinite(v) for v in (west, south, east, north)):
        raise TileSourceError("its bounds are not finite numbers")
    west, east = max(-180.0, min(west, east)), min(180.0, max(west, east))
    south, north = max(-MERCATOR_LAT, min(south, north)), min(MERCATOR_LAT, max(south, north))
    if west >= east or south >= north:
        raise TileSourceError("its bounds are empty")
    return (west, south, east, north)


def parse_bounds(text: str) -> tuple[float, float, float, float] | None:
    """MBTiles/TileJSON ``"west,south,east,north"``; None when absent or not four numbers."""
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != 4:
        return None
    try:
        w, s, e, n = (float(p) for p in parts)
    except ValueError:
        return None
    return (w, s, e, n)


def check_zooms(min_zoom: int, max_zoom: int) -> tuple[int, int]:
    """Zoom levels in 0..MAX_ZOOM with min <= max."""
    if not (0 <= min_zoom <= max_zoom <= MAX_ZOOM):
        raise TileSourceError(f"its zoom levels {min_zoom}..{max_zoom} are not within 0..{MAX_ZOOM}")
    return min_zoom, max_zoom
