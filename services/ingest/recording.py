"""A recorded flight: which telemetry source reads its file, and when its video's first frame was captured.

The video's start on the telemetry's clock is what aligns the two: the KLV inside a transport stream says
it exactly (the precision time stamp of the packet at the first frame's PTS), a DJI SRT file says it by its
cue times (cue time 0 is the first frame), and a flight log (tlog, DataFlash, ULog) does not say it at all:
the video is taken to start at the log's first sample unless told otherwise (``offset``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path

from services.ingest.assets import (
    DataFlashTelemetry,
    FileTelemetryConfig,
    KlvFileTelemetry,
    SrtTelemetry,
    TlogTelemetry,
    UlogTelemetry,
)
from shared.media.errors import MediaError
from shared.media.mpegts import KlvClock, KlvUnit, TsReader, VideoUnit
from shared.protocols import TelemetryFormat, detect_format, read_telemetry_file
from shared.protocols.detect import SNIFF_BYTES
from shared.protocols.dji_srt import parse_srt
from shared.protocols.dji_telemetry import srt_video_start
from shared.protocols.errors import ProtocolError
from shared.protocols.klv_stream import KlvStreamReader

logger = logging.getLogger(__name__)

TS_PROBE_UNITS = 2000
"""Units of a transport stream read at most to find the first frame's KLV time (a minute of video and KLV)."""


class RecordingError(ValueError):
    """The recording cannot be played: an unreadable telemetry file, or no way to place the video in time."""


@dataclass(frozen=True, slots=True)
class Recording:
    """A video and its telemetry file, placed on one clock."""

    video: Path
    telemetry: Path
    format: TelemetryFormat
    video_start: datetime
    """UTC capture time of the video's first frame, on the telemetry's clock."""
    start_from: str
    """Where ``video_start`` came from, in words (for the operator)."""


def telemetry_format(path: Path, fmt: TelemetryFormat | None = None) -> TelemetryFormat:
    """The format of a telemetry file (``fmt`` when given); raises :class:`RecordingError`."""
    if fmt is not None:
        return fmt
    try:
        with path.open("rb") as handle:
            return detect_format(handle.read(SNIFF_BYTES))
    except OSError as exc:
        raise RecordingError(f"cannot read {path}: {exc.strerror or exc}") from exc
    except ProtocolError as exc:
        raise RecordingError(f"{path}: {exc}") from exc


def telemetry_source(
    path: Path, fmt: TelemetryFormat, *, utc_offset_h: float = 0.0, start_time: datetime | None = None
) -> FileTelemetryConfig:
    """The ingest telemetry source that reads a file of this format."""
    if fmt == "tlog":
        return TlogTelemetry(kind="tlog", path=path)
    if fmt == "dataflash":
        return DataFlashTelemetry(kind="dataflash", path=path)
    if fmt == "ulog":
        return UlogTelemetry(kind="ulog", path=path)
    if fmt in ("klv", "mpegts"):
        return KlvFileTelemetry(kind="klv_file", path=path)
    if fmt == "srt":
        return SrtTelemetry(kind="srt", path=path, utc_offset_h=utc_offset_h, start_time=start_time)
    raise RecordingError(f"{path}: {fmt} telemetry is the platform's own; publish it on the bus instead")


def ts_video_start(path: Path) -> datetime | None:
    """The capture time of a transport stream's first video frame from its KLV, or None (no video, no KLV
    time stamp near it, not a transport stream)."""
    try:
        reader = TsReader(path)
    except MediaError:
        return None
    klv, clock = KlvStreamReader(), KlvClock()
    first: int | None = None
    try:
        for n, unit in enumerate(reader):
            if isinstance(unit, VideoUnit) and first is None:
                first = unit.pts
            elif isinstance(unit, KlvUnit) and unit.pts is not None:
                for _, ls in klv.feed(unit.data):
                    if ls.precision_time_us is not None:
                        clock.add(unit.pts, ls.precision_time_us)
            if (first is not None and len(clock) and (unit.pts or 0) > first) or n >= TS_PROBE_UNITS:
                break
    except MediaError as exc:
        logger.warning("%s: transport stream unreadable after its start: %s", path.name, exc)
    finally:
        reader.close()
    us = clock.time_us(first) if first is not None else None
    return datetime.fromtimestamp(us / 1e6, UTC) if us is not None else None


def _first_sample(path: Path, fmt: TelemetryFormat, utc_offset_h: float) -> datetime:
    try:
        samples, _ = read_telemetry_file(path, fmt=fmt, utc_offset=timedelta(hours=utc_offset_h))
    except (OSError, ProtocolError) as exc:
        raise RecordingError(f"{path}: {exc}") from exc
    if not samples:
        raise RecordingError(f"{path}: no readable telemetry sample")
    return min(s.sample_time for s in samples)


def place(
    video: Path,
    telemetry: Path,
    *,
    fmt: TelemetryFormat | None = None,
    video_start: datetime | None = None,
    offset_s: float = 0.0,
    utc_offset_h: float = 0.0,
    srt_start: datetime | None = None,
) -> Recording:
    """Place the video on the telemetry's clock: ``video_start`` when given, else what the files say,
    moved by ``offset_s`` (the video starts that much later); raises :class:`RecordingError`."""
    found = telemetry_format(telemetry, fmt)
    offset = timedelta(seconds=offset_s)
    if video_start is not None:
        return Recording(video, telemetry, found, video_start + offset, "given")
    start: datetime | None = None
    origin = ""
    if found == "mpegts":
        start, origin = ts_video_start(video), "the KLV time stamp at the first frame"
    elif found == "srt":
        try:
            records, _ = parse_srt(telemetry.read_bytes())
        except OSError as exc:
            raise RecordingError(f"cannot read {telemetry}: {exc.strerror or exc}") from exc
        start = srt_video_start(records, utc_offset=timedelta(hours=utc_offset_h), start_time=srt_start)
        origin = "the SRT cue times"
    if start is None:
        start, origin = _first_sample(telemetry, found, utc_offset_h), "the telemetry's first sample"
    return Recording(video, telemetry, found, start + offset, origin)
