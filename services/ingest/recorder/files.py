"""Segment files on disk: ``{root}/{asset}/{camera}/{YYYYMMDD}/{START}-{END}.ts`` (UTC, milliseconds).

A segment is written under a ``.part`` name and renamed once closed, so every ``.ts`` file is whole; a
``.part`` left by a crash is removed at the next start. The name carries the segment's times, so the
folder is its own index (no database on ingest's disk).
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

logger = logging.getLogger(__name__)

STAMP = "%Y%m%dT%H%M%S"
_NAME = re.compile(r"^(\d{8}T\d{6})(\d{3})Z-(\d{8}T\d{6})(\d{3})Z\.ts$")
PART = ".part"


def stamp(t: datetime) -> str:
    """A UTC time as a file-name stamp (``20261220T051900123Z``)."""
    t = t.astimezone(UTC)
    return f"{t.strftime(STAMP)}{t.microsecond // 1000:03d}Z"


def _parse(day: str, ms: str) -> datetime:
    return datetime.strptime(day, STAMP).replace(tzinfo=UTC, microsecond=int(ms) * 1000)


@dataclass(frozen=True, slots=True)
class SegmentFile:
    """A closed segment on disk."""

    path: Path
    relative: str
    """Its path under the recordings root (``asset/camera/day/name.ts``): what the bus and HTTP name it by."""
    start: datetime
    end: datetime
    bytes: int


class CameraFolder:
    """One camera's folder under the recordings root."""

    def __init__(self, root: Path, asset: str, camera: str) -> None:
        self.root = root
        self.asset = asset
        self.camera = camera
        self.path = root / asset / camera

    def part_path(self, start: datetime) -> Path:
        """Where a segment starting at ``start`` is written while open."""
        return self.path / start.astimezone(UTC).strftime("%Y%m%d") / f"{stamp(start)}{PART}"

    def close_part(self, part: Path, start: datetime, end: datetime) -> SegmentFile:
        """Rename a written part to its final name; returns the segment."""
        final = part.parent / f"{stamp(start)}-{stamp(end)}.ts"
        part.replace(final)
        return self.segment(final)

    def segment(self, path: Path) -> SegmentFile:
        """The segment of a final file name; raises ValueError for a name that is not one."""
        match = _NAME.match(path.name)
        if match is None:
            raise ValueError(f"not a segment name: {path.name}")
        start, end = _parse(match[1], match[2]), _parse(match[3], match[4])
        return SegmentFile(path, path.relative_to(self.root).as_posix(), start, end, path.stat().st_size)

    def scan(self) -> list[SegmentFile]:
        """Every closed segment, oldest first; parts left by a crash are removed."""
        found: list[SegmentFile] = []
        if not self.path.is_dir():
            return found
        for path in sorted(self.path.glob("*/*")):
            if path.name.endswith(PART):
                logger.warning("%s/%s: removing %s, left open by a stop", self.asset, self.camera, path.name)
                path.unlink(missing_ok=True)
                continue
            try:
                found.append(self.segment(path))
            except (ValueError, OSError):
                continue
        found.sort(key=lambda s: s.start)
        return found


_RELATIVE = re.compile(r"^([A-Za-z0-9_-]{1,64})/([A-Za-z0-9_-]{1,64})/(\d{8})/(\d{8}T\d{9}Z-\d{8}T\d{9}Z\.ts)$")


def resolve(root: Path, relative: str) -> Path | None:
    """The file of a segment's relative path, or None when the path is no segment path or no such file."""
    if _RELATIVE.match(relative) is None:
        return None
    path = root / relative
    return path if path.is_file() else None
