"""How much room a disk has: a probe the recorder asks (injectable, so a test can fill a disk)."""

from __future__ import annotations

import logging
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class DiskSpace:
    """The size and free bytes of the file system holding a folder."""

    total: int
    free: int

    @property
    def free_share(self) -> float:
        """Free bytes as a share of the whole (0 when the size is unknown)."""
        return self.free / self.total if self.total > 0 else 0.0


DiskProbe = Callable[[Path], DiskSpace]


def disk_space(path: Path) -> DiskSpace:
    """The file system's own figures (``statvfs``: what an unprivileged writer may use)."""
    usage = shutil.disk_usage(path)
    return DiskSpace(usage.total, usage.free)
