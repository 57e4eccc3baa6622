"""A clip: a time range cut out of recorded MPEG-TS segments, remuxed as MPEG-TS (KLV kept) or MP4 (video).

Each segment's units are placed on the UTC timeline by the segment's start (the capture time of its first
frame, at PTS :data:`~shared.media.mpegts.START_PTS`, as the recorder writes them). The clip starts at the
last keyframe at or before the asked start (a player needs one) and ends before the asked end; its PTS start
again at ``START_PTS``, so a gap between segments stays a gap in the clip's timeline.
"""

from __future__ import annotations

import io
import logging
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path
from typing import Literal

from shared.media.errors import MediaError
from shared.media.h264 import CLOCK_RATE, H264Decoder, starts_stream
from shared.media.mpegts import START_PTS, KlvUnit, TsReader, VideoUnit
from shared.media.remux import Mp4Remuxer, TsRemuxer

logger = logging.getLogger(__name__)

ClipFormat = Literal["ts", "mp4"]


@dataclass(frozen=True, slots=True)
class ClipSegment:
    """One recorded segment: its start (UTC, the first frame's capture time) and its bytes or file."""

    start: datetime
    data: bytes | Path


@dataclass(frozen=True, slots=True)
class _Timed:
    t: datetime
    offset: int
    """The unit's PTS minus START_PTS of its segment (ticks from the segment's start)."""
    unit: VideoUnit | KlvUnit
    keyframe: bool


@dataclass(frozen=True, slots=True)
class Clip:
    """What was written."""

    start: datetime | None
    """Capture time of the clip's first frame (None: no frame in the range)."""
    frames: int
    klv_units: int


def _units(segment: ClipSegment) -> Iterator[_Timed]:
    source = io.BytesIO(segment.data) if isinstance(segment.data, bytes) else segment.data
    try:
        reader = TsReader(source)
    except MediaError as exc:
        logger.warning("a recorded segment from %s is unreadable: %s", segment.start.isoformat(), exc)
        return
    try:
        for unit in reader:
            if unit.pts is None:
                continue
            offset = unit.pts - START_PTS
            t = segment.start + timedelta(seconds=offset / CLOCK_RATE)
            keyframe = isinstance(unit, VideoUnit) and starts_stream(bytes(unit.packet))
            yield _Timed(t, offset, unit, keyframe)
    except MediaError as exc:
        logger.warning("a recorded segment from %s is cut short: %s", segment.start.isoformat(), exc)
    finally:
        reader.close()


def _select(segments: Iterable[ClipSegment], start: datetime, end: datetime) -> list[_Timed]:
    """The units from the last keyframe at or before ``start`` (else the first after it) up to ``end``."""
    kept: list[_Timed] = []
    for segment in sorted(segments, key=lambda s: s.start):
        for timed in _units(segment):
            if timed.t >= end:
                break
            if timed.keyframe and timed.t <= start:
                kept = []  # a later keyframe still before the start: begin there
            if timed.keyframe or kept:
                kept.append(timed)
    first = next((i for i, timed in enumerate(kept) if timed.keyframe), None)
    return kept[first:] if first is not None else []


def _size(first: _Timed) -> tuple[int, int]:
    assert isinstance(first.unit, VideoUnit)
    frames = H264Decoder().decode(first.unit.packet)
    if not frames:
        raise MediaError("the clip's first keyframe does not decode")
    return frames[0].width, frames[0].height


def write_clip(
    segments: Iterable[ClipSegment], start: datetime, end: datetime, sink: io.BytesIO, fmt: ClipFormat = "ts"
) -> Clip:
    """Write the clip of ``[start, end)`` into ``sink``; raises :class:`MediaError` when nothing can be cut."""
    if end <= start:
        raise ValueError("the clip's end must be after its start")
    units = _select(segments, start, end)
    if not units:
        return Clip(None, 0, 0)
    origin = units[0].t
    remuxer: TsRemuxer | Mp4Remuxer = TsRemuxer(sink) if fmt == "ts" else Mp4Remuxer(sink, *_size(units[0]))
    klv = 0
    try:
        for timed in units:
            if timed.t < origin:
                continue
            pts = START_PTS + round((timed.t - origin).total_seconds() * CLOCK_RATE)
            unit = timed.unit
            if isinstance(unit, VideoUnit):
                packet = unit.packet
                delta = packet.dts - packet.pts if packet.dts is not None and packet.pts is not None else -1
                remuxer.video(bytes(unit.packet), pts, pts + delta, keyframe=timed.keyframe)
            elif isinstance(remuxer, TsRemuxer):
                remuxer.klv(unit.data, pts)
                klv += 1
    finally:
        remuxer.close()
    return Clip(origin, remuxer.video_units, klv)
