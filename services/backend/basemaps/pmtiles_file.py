"""PMTiles v3 (one file: header, directories, tiles) through the ``pmtiles`` package's reader."""

from __future__ import annotations

import mmap
from pathlib import Path
from typing import Any, BinaryIO

from pmtiles.reader import Reader
from pmtiles.tile import Compression, MagicNumberNotFound, SpecVersionUnsupported, TileType

from services.backend.basemaps.tiles import (
    MEDIA_TYPES,
    LayerInfo,
    Tile,
    TileSourceError,
    check_zooms,
    clamp_bounds,
    kind_of,
)

_FORMATS = {
    TileType.MVT: "pbf",
    TileType.PNG: "png",
    TileType.JPEG: "jpg",
    TileType.WEBP: "webp",
    TileType.AVIF: "avif",
}
_ENCODINGS = {Compression.NONE: None, Compression.UNKNOWN: None, Compression.GZIP: "gzip"}


class PmTiles:
    """One PMTiles file, memory-mapped (reads are thread-safe)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._file: BinaryIO | None = path.open("rb")
        try:
            self._map = mmap.mmap(self._file.fileno(), 0, access=mmap.ACCESS_READ)
        except ValueError as exc:
            self.close()
            raise TileSourceError("the file is empty") from exc
        self._reader = Reader(self._get_bytes)
        try:
            self.info, self._encoding = self._describe()
        except (MagicNumberNotFound, SpecVersionUnsupported) as exc:
            self.close()
            raise TileSourceError("not a PMTiles version 3 file (wrong magic number or version)") from exc
        except TileSourceError:
            self.close()
            raise
        except (OSError, ValueError, EOFError) as exc:
            self.close()
            raise TileSourceError(f"unreadable PMTiles file: {exc}") from exc

    def _get_bytes(self, offset: int, length: int) -> bytes:
        return self._map[offset : offset + length]

    def _describe(self) -> tuple[LayerInfo, str | None]:
        header = self._reader.header()
        if header["internal_compression"] != Compression.GZIP:
            raise TileSourceError("its directories are not gzip-compressed (the only kind the reader reads)")
        tile_format = _FORMATS.get(header["tile_type"])
        if tile_format is None:
            raise TileSourceError(
                f"its tile type {header['tile_type'].name} is not served (MVT, PNG, JPEG, WEBP, AVIF)"
            )
        if header["tile_compression"] not in _ENCODINGS:
            raise TileSourceError(
                f"its tiles are {header['tile_compression'].name}-compressed; re-encode them with gzip or none"
            )
        metadata: dict[str, Any] = {}
        if header["metadata_length"]:
            loaded = self._reader.metadata()
            metadata = loaded if isinstance(loaded, dict) else {}
        layers = metadata.get("vector_layers") or []
        corners = ("min_lon_e7", "min_lat_e7", "max_lon_e7", "max_lat_e7")
        west, south, east, north = (header[k] / 1e7 for k in corners)
        info = LayerInfo(
            name=str(metadata.get("name") or self.path.stem),
            kind=kind_of(tile_format),
            source="pmtiles",
            tile_format=tile_format,
            min_zoom=check_zooms(header["min_zoom"], header["max_zoom"])[0],
            max_zoom=header["max_zoom"],
            bounds=clamp_bounds((west, south, east, north)),
            attribution=str(metadata.get("attribution") or ""),
            vector_layers=tuple(str(v["id"]) for v in layers if isinstance(v, dict) and "id" in v),
        )
        return info, _ENCODINGS[header["tile_compression"]]

    def tile(self, z: int, x: int, y: int) -> Tile | None:
        """The tile at XYZ, or None."""
        data = self._reader.get(z, x, y)
        if not data:
            return None
        return Tile(bytes(data), MEDIA_TYPES[self.info.tile_format], self._encoding)

    def close(self) -> None:
        """Unmap and close the file."""
        mapping = getattr(self, "_map", None)
        if mapping is not None:
            mapping.close()
            self._map = None  # type: ignore[assignment]
        if self._file is not None:
            self._file.close()
            self._file = None
