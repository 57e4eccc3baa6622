"""The base layers found in the operator's folders, rescanned when the folders change.

A file is recognised by its extension (``.mbtiles``, ``.pmtiles``, ``.tif``/``.tiff``); one that cannot be read is
listed with the reason, never served. Ids come from file names (lowercase, ``[a-z0-9_-]``), unique across folders.
"""

from __future__ import annotations

import logging
import re
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from services.backend.basemaps.geotiff import GeoTiff
from services.backend.basemaps.mbtiles import MbTiles
from services.backend.basemaps.pmtiles_file import PmTiles
from services.backend.basemaps.tiles import TileSource, TileSourceError

logger = logging.getLogger(__name__)

OPENERS: dict[str, Callable[[Path], TileSource]] = {
    ".mbtiles": MbTiles,
    ".pmtiles": PmTiles,
    ".tif": GeoTiff,
    ".tiff": GeoTiff,
}
RESCAN_S = 2.0
"""Listings and tile requests rescan the folders (a directory listing and a stat per file) at most this often."""

Signature = tuple[int, int]


@dataclass(frozen=True, slots=True)
class Problem:
    """A file in a base-layer folder that is not served, and why."""

    file: str
    error: str


@dataclass(frozen=True, slots=True)
class Entry:
    """A served file: its id, path, version (size and mtime) and open source."""

    ident: str
    path: Path
    signature: Signature
    source: TileSource

    @property
    def version(self) -> str:
        """Changes whenever the file does (ETags of its tiles)."""
        return f"{self.signature[0]:x}-{self.signature[1]:x}"


def file_id(path: Path) -> str:
    """An id from a file name: ``Athens Ortho.tif`` -> ``athens-ortho``."""
    stem = re.sub(r"[^a-z0-9_-]+", "-", path.stem.lower()).strip("-")
    return stem[:48] or "layer"


def _signature(path: Path) -> Signature | None:
    try:
        st = path.stat()
    except OSError:
        return None
    return (st.st_size, st.st_mtime_ns)


class Catalogue:
    """Tile sources of every recognised file in ``folders`` (missing folders are simply empty)."""

    def __init__(self, folders: Sequence[Path], clock: Callable[[], float] = time.monotonic) -> None:
        self.folders = tuple(folders)
        self._clock = clock
        self._lock = threading.Lock()
        self._entries: dict[str, Entry] = {}
        self._problems: list[Problem] = []
        self._scanned_at = -float("inf")

    def _files(self) -> list[Path]:
        found: list[Path] = []
        for folder in self.folders:
            try:
                children = sorted(folder.iterdir())
            except OSError:
                continue
            found += [p for p in children if p.suffix.lower() in OPENERS and p.is_file() and not p.name.startswith(".")]
        return found

    def scan(self, *, force: bool = False) -> None:
        """Open new and changed files, close removed ones (at most every RESCAN_S unless forced)."""
        with self._lock:
            now = self._clock()
            if not force and now - self._scanned_at < RESCAN_S:
                return
            self._scanned_at = now
            by_path = {e.path: e for e in self._entries.values()}
            entries: dict[str, Entry] = {}
            problems: list[Problem] = []
            for path in self._files():
                signature = _signature(path)
                if signature is None:
                    continue
                ident = file_id(path)
                n = 2
                while ident in entries:
                    ident, n = f"{file_id(path)}-{n}", n + 1
                old = by_path.pop(path, None)
                if old is not None and old.signature == signature:
                    entries[ident] = Entry(ident, path, signature, old.source)
                    continue
                if old is not None:
                    old.source.close()
                try:
                    source = OPENERS[path.suffix.lower()](path)
                except (TileSourceError, OSError) as exc:
                    problems.append(Problem(path.name, str(exc)))
                    logger.warning("base layer %s not served: %s", path, exc)
                    continue
                entries[ident] = Entry(ident, path, signature, source)
                logger.info("base layer %s: %s (%s %s)", ident, path, source.info.source, source.info.kind)
            for gone in by_path.values():
                gone.source.close()
            self._entries, self._problems = entries, problems

    def entries(self) -> tuple[list[Entry], list[Problem]]:
        """Every served file and every refused one (after a rescan when due)."""
        self.scan()
        return list(self._entries.values()), list(self._problems)

    def get(self, ident: str) -> Entry | None:
        """The entry of ``ident`` (after a rescan when due), or None."""
        self.scan()
        return self._entries.get(ident)

    def close(self) -> None:
        """Close every source."""
        with self._lock:
            for entry in self._entries.values():
                entry.source.close()
            self._entries = {}
