"""MBTiles 1.3 (a SQLite database of tiles in TMS rows) through the standard library's sqlite3."""

from __future__ import annotations

import json
import sqlite3
import threading
from collections.abc import Iterable
from pathlib import Path
from urllib.parse import quote

from services.backend.basemaps.tiles import (
    MEDIA_TYPES,
    LayerInfo,
    Tile,
    TileSourceError,
    check_zooms,
    clamp_bounds,
    kind_of,
    parse_bounds,
    sniff_format,
)

_FORMATS = {"png": "png", "jpg": "jpg", "jpeg": "jpg", "webp": "webp", "pbf": "pbf", "mvt": "pbf"}
_TILE = "SELECT tile_data FROM tiles WHERE zoom_level = ? AND tile_column = ? AND tile_row = ?"


def _connect(path: Path) -> sqlite3.Connection:
    uri = f"file:{quote(str(path.resolve()))}?mode=ro"
    return sqlite3.connect(uri, uri=True, check_same_thread=False, cached_statements=16)


class MbTiles:
    """One MBTiles file, read-only, with a connection per thread (closed together, from any thread)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._local = threading.local()
        self._connections: list[sqlite3.Connection] = []
        self._lock = threading.Lock()
        try:
            self.info = self._describe(self._connection())
        except sqlite3.DatabaseError as exc:
            self.close()
            raise TileSourceError(f"not a readable MBTiles (SQLite) file: {exc}") from exc
        except TileSourceError:
            self.close()
            raise

    def _connection(self) -> sqlite3.Connection:
        conn: sqlite3.Connection | None = getattr(self._local, "conn", None)
        if conn is None:
            conn = _connect(self.path)
            self._local.conn = conn
            with self._lock:
                self._connections.append(conn)
        return conn

    def _describe(self, conn: sqlite3.Connection) -> LayerInfo:
        names = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type IN ('table', 'view')")}
        if "tiles" not in names:
            raise TileSourceError("not an MBTiles file: it has no tiles table")
        meta: dict[str, str] = {}
        if "metadata" in names:
            meta = {str(k): str(v) for k, v in conn.execute("SELECT name, value FROM metadata")}
        row = conn.execute("SELECT MIN(zoom_level), MAX(zoom_level) FROM tiles").fetchone()
        if row is None or row[0] is None:
            raise TileSourceError("its tiles table is empty")
        min_zoom, max_zoom = check_zooms(int(meta.get("minzoom", row[0])), int(meta.get("maxzoom", row[1])))
        tile_format = _FORMATS.get(meta.get("format", "").lower())
        if tile_format is None:
            first = conn.execute("SELECT tile_data FROM tiles LIMIT 1").fetchone()
            tile_format = sniff_format(bytes(first[0])) if first and first[0] else None
        if tile_format is None:
            raise TileSourceError(
                "its tile format is unknown (metadata 'format' is missing and tiles are unrecognised)"
            )
        bounds = parse_bounds(meta.get("bounds", "")) or self._tile_extent(conn, max_zoom)
        layers: tuple[str, ...] = ()
        if tile_format == "pbf":
            layers = _vector_layers(meta.get("json", ""))
        return LayerInfo(
            name=meta.get("name") or self.path.stem,
            kind=kind_of(tile_format),
            source="mbtiles",
            tile_format=tile_format,
            min_zoom=min_zoom,
            max_zoom=max_zoom,
            bounds=clamp_bounds(bounds),
            attribution=meta.get("attribution", ""),
            vector_layers=layers,
        )

    @staticmethod
    def _tile_extent(conn: sqlite3.Connection, zoom: int) -> tuple[float, float, float, float]:
        """Bounds of the tiles at ``zoom`` (for files without a bounds entry)."""
        import morecantile

        row = conn.execute(
            "SELECT MIN(tile_column), MAX(tile_column), MIN(tile_row), MAX(tile_row) FROM tiles WHERE zoom_level = ?",
            (zoom,),
        ).fetchone()
        x0, x1, r0, r1 = (int(v) for v in row)
        n = (1 << zoom) - 1
        tms = morecantile.tms.get("WebMercatorQuad")
        nw = tms.bounds(morecantile.Tile(x0, n - r1, zoom))
        se = tms.bounds(morecantile.Tile(x1, n - r0, zoom))
        return (nw.left, se.bottom, se.right, nw.top)

    def tile(self, z: int, x: int, y: int) -> Tile | None:
        """The tile at XYZ: MBTiles rows count from the south (TMS)."""
        row = self._connection().execute(_TILE, (z, x, (1 << z) - 1 - y)).fetchone()
        if row is None or not row[0]:
            return None
        data = bytes(row[0])
        fmt = self.info.tile_format
        return Tile(data, MEDIA_TYPES[fmt], "gzip" if fmt == "pbf" and data[:2] == b"\x1f\x8b" else None)

    def close(self) -> None:
        """Close every thread's connection."""
        with self._lock:
            for conn in self._connections:
                conn.close()
            self._connections.clear()
        self._local = threading.local()


def _vector_layers(text: str) -> tuple[str, ...]:
    """Layer ids of the MBTiles ``json`` metadata entry (``vector_layers``)."""
    try:
        doc = json.loads(text) if text else {}
    except json.JSONDecodeError:
        return ()
    layers = doc.get("vector_layers") if isinstance(doc, dict) else None
    if not isinstance(layers, list):
        return ()
    return tuple(str(v["id"]) for v in layers if isinstance(v, dict) and "id" in v)


def write_mbtiles(path: Path, tiles: Iterable[tuple[int, int, int, bytes]], metadata: dict[str, str]) -> int:
    """Write an MBTiles file from XYZ tiles (y from the north) and metadata entries; returns the tile count."""
    conn = sqlite3.connect(path)
    try:
        conn.executescript(
            "CREATE TABLE metadata (name TEXT, value TEXT);"
            "CREATE TABLE tiles (zoom_level INTEGER, tile_column INTEGER, tile_row INTEGER, tile_data BLOB);"
            "CREATE UNIQUE INDEX tile_index ON tiles (zoom_level, tile_column, tile_row);"
        )
        conn.executemany("INSERT INTO metadata VALUES (?, ?)", sorted(metadata.items()))
        count = 0
        for z, x, y, data in tiles:
            conn.execute("INSERT INTO tiles VALUES (?, ?, ?, ?)", (z, x, (1 << z) - 1 - y, sqlite3.Binary(data)))
            count += 1
        conn.commit()
        return count
    finally:
        conn.close()
