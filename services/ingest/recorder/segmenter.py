"""Cutting a camera's units into segments: a new one at the first keyframe past ``segment_s``, or after a gap.

Units come as the source sent them: H.264 access units with their PTS (and DTS) and capture time, KLV units
with their PTS. A segment begins at a keyframe with a known capture time; its units are rebased so that its
first frame has PTS :data:`~shared.media.mpegts.START_PTS` (a KLV unit that trails the frame it describes
across a cut keeps its place just before that). A PTS that goes back, or jumps by more than
:data:`MAX_JUMP_S` (the sender restarted), ends the segment; so does a gap (units dropped on the way).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path
from typing import BinaryIO

import av

from services.ingest.recorder.files import CameraFolder, SegmentFile
from shared.media.h264 import CLOCK_RATE
from shared.media.mpegts import START_PTS
from shared.media.remux import TsRemuxer

logger = logging.getLogger(__name__)

MAX_JUMP_S = 5.0
DEFAULT_FRAME_S = 1 / 30
Opener = Callable[[Path], BinaryIO]


def open_file(path: Path) -> BinaryIO:
    """A new file for a segment (its day folder made)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    return path.open("wb")


@dataclass(frozen=True, slots=True)
class VideoIn:
    """An H.264 access unit as received."""

    data: bytes
    pts: int
    dts: int | None
    keyframe: bool
    stamp: datetime | None
    """Its capture time (UTC), None while the stream's clock is not known yet."""


@dataclass(frozen=True, slots=True)
class KlvIn:
    """A KLV unit as received."""

    data: bytes
    pts: int


@dataclass(frozen=True, slots=True)
class Closed:
    """A segment finished: its file, and the units in it."""

    segment: SegmentFile
    frames: int
    klv_units: int


class _Open:
    """The segment being written."""

    def __init__(self, part: Path, handle: BinaryIO, remuxer: TsRemuxer, first: VideoIn) -> None:
        assert first.stamp is not None
        self.part = part
        self.handle = handle
        self.remuxer = remuxer
        self.start: datetime = first.stamp
        self.first_pts = first.pts
        self.last_pts = first.pts
        self.frame_ticks = round(DEFAULT_FRAME_S * CLOCK_RATE)

    def end(self) -> datetime:
        ticks = self.last_pts - self.first_pts + self.frame_ticks
        return self.start + timedelta(seconds=ticks / CLOCK_RATE)


class Segmenter:
    """Writes one camera's segments into its folder; :meth:`video` returns the segment a keyframe closed."""

    def __init__(self, folder: CameraFolder, segment_s: float, *, opener: Opener = open_file) -> None:
        self.folder = folder
        self.segment_ticks = round(segment_s * CLOCK_RATE)
        self.opener = opener
        self._open: _Open | None = None

    @property
    def recording(self) -> bool:
        """Whether a segment is open."""
        return self._open is not None

    def video(self, unit: VideoIn) -> Closed | None:
        """Write an access unit (opening or cutting at keyframes); raises OSError or FFmpegError on a failed write."""
        closed = None
        current = self._open
        if current is not None:
            jump = unit.pts - current.last_pts
            if jump <= 0 or jump > MAX_JUMP_S * CLOCK_RATE:
                logger.info("%s/%s: PTS jumped by %d ticks; new segment", self.folder.asset, self.folder.camera, jump)
                closed, current = self.close(), None
            elif unit.keyframe and unit.pts - current.first_pts >= self.segment_ticks:
                closed, current = self.close(unit.stamp), None  # ends where the next begins: no gap, no overlap
        if current is None:
            if not unit.keyframe or unit.stamp is None:
                return closed
            current = self._start(unit)
        if unit.pts > current.last_pts:
            current.frame_ticks = unit.pts - current.last_pts
            current.last_pts = unit.pts
        pts = START_PTS + unit.pts - current.first_pts
        dts = None if unit.dts is None else START_PTS + unit.dts - current.first_pts
        current.remuxer.video(unit.data, pts, dts, keyframe=unit.keyframe)
        return closed

    def klv(self, unit: KlvIn) -> None:
        """Write a KLV unit into the open segment (none open: dropped, as is the video)."""
        current = self._open
        if current is None:
            return
        pts = START_PTS + unit.pts - current.first_pts
        if pts >= 0:
            current.remuxer.klv(unit.data, pts)

    def _start(self, unit: VideoIn) -> _Open:
        assert unit.stamp is not None
        part = self.folder.part_path(unit.stamp)
        handle = self.opener(part)
        try:
            remuxer = TsRemuxer(handle)
        except Exception:
            handle.close()
            part.unlink(missing_ok=True)
            raise
        self._open = _Open(part, handle, remuxer, unit)
        return self._open

    def close(self, end: datetime | None = None) -> Closed | None:
        """End the open segment and give it its final name (``end``: the next segment's start, when one follows
        at once; else just after its last frame); a segment that cannot be finished is removed."""
        current, self._open = self._open, None
        if current is None:
            return None
        try:
            try:
                current.remuxer.close()
            finally:
                current.handle.close()
            if current.remuxer.video_units == 0:
                current.part.unlink(missing_ok=True)
                return None
            last = current.end()
            finish = end if end is not None and current.start < end <= last + timedelta(seconds=1) else last
            segment = self.folder.close_part(current.part, current.start, finish)
            return Closed(segment, current.remuxer.video_units, current.remuxer.klv_units)
        except (OSError, av.error.FFmpegError) as exc:
            logger.warning("%s/%s: segment %s lost: %s", self.folder.asset, self.folder.camera, current.part.name, exc)
            current.part.unlink(missing_ok=True)
            return None
