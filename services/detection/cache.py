"""The detection service's detectors by name: each loaded once, and loaded again when its files change.

Every ``check_s`` seconds (on the worker's own calls, so between batches, never inside one) the files a
detector was built from are looked at (modification time, size, inode); when they differ from what was
loaded, a new detector is built and replaces the old one for the next frames. A file that does not load yet
(being copied, or broken) keeps the previous detector working and is tried again when it changes once more.
A detector that could not be loaded at all is tried again the same way, so a model dropped in later is used.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from services.detection.detector import Detector

logger = logging.getLogger(__name__)

DetectorFactory = Callable[[str, Path | None, int | None], Detector]
FileLister = Callable[[str, Path | None], Sequence[Path]]
Signature = tuple[tuple[str, int, int, int] | tuple[str], ...]


def signature(paths: Sequence[Path]) -> Signature:
    """What identifies the current content of ``paths``: (path, mtime ns, size, inode), or (path,) if missing."""
    out: list[tuple[str, int, int, int] | tuple[str]] = []
    for path in paths:
        try:
            st = os.stat(path)
        except OSError:
            out.append((str(path),))
            continue
        out.append((str(path), st.st_mtime_ns, st.st_size, st.st_ino))
    return tuple(out)


@dataclass
class _Entry:
    detector: Detector | None
    signature: Signature
    checked: float


class DetectorCache:
    """Detectors by name, reloaded when their files change (see the module's docstring)."""

    def __init__(
        self,
        factory: DetectorFactory,
        files: FileLister,
        models_dir: Path | None,
        threads: int | None,
        check_s: float,
        clock: Callable[[], float],
    ) -> None:
        self._factory = factory
        self._files = files
        self._models_dir = models_dir
        self._threads = threads
        self._check_s = check_s
        self._clock = clock
        self._entries: dict[str, _Entry] = {}
        self.counters = {"loaded": 0, "reloaded": 0, "load_errors": 0}

    def get(self, name: str) -> Detector | None:
        """The detector called ``name`` (its newest loadable version); None while none could be loaded."""
        now = self._clock()
        entry = self._entries.get(name)
        if entry is None:
            entry = self._entries[name] = self._load(name, None, now)
        elif self._check_s > 0 and now - entry.checked >= self._check_s:
            entry.checked = now
            if signature(self._files(name, self._models_dir)) != entry.signature:
                entry = self._entries[name] = self._load(name, entry, now)
        return entry.detector

    def _load(self, name: str, previous: _Entry | None, now: float) -> _Entry:
        seen = signature(self._files(name, self._models_dir))
        try:
            detector = self._factory(name, self._models_dir, self._threads)
        except Exception as exc:  # a user's file fails in its library's own way (onnxruntime's InvalidProtobuf...)
            self.counters["load_errors"] += 1
            kept = previous.detector if previous else None
            if kept is None:
                logger.error("detector %r cannot be loaded: %s; its frames are skipped", name, exc)
            else:
                logger.error("detector %r changed but does not load: %s; the previous one goes on", name, exc)
            return _Entry(kept, seen, now)
        if previous is None or previous.detector is None:
            self.counters["loaded"] += 1
        else:
            self.counters["reloaded"] += 1
            logger.info("detector %r reloaded from its changed files", name)
        return _Entry(detector, seen, now)
