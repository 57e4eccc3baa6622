"""A small H.264 + ST 0601 KLV transport stream for the recording tests, and a feeder that offers its units."""

from __future__ import annotations

import io
from datetime import UTC, datetime, timedelta

import numpy as np

from shared.media.h264 import CLOCK_RATE, H264Settings, starts_stream
from shared.media.mpegts import START_PTS, KlvUnit, TsReader, TsWriter, VideoUnit
from shared.protocols.sample import to_unix_us
from shared.protocols.st0601 import UasLocalSet, encode_local_set

T0 = (datetime.now(UTC) - timedelta(hours=1)).replace(microsecond=0)
"""Recent: retention keeps what the tests record."""
SIZE = (160, 96)


def klv_at(t: datetime) -> bytes:
    """One ST 0601 packet stamped ``t``."""
    return encode_local_set(
        UasLocalSet(precision_time_us=to_unix_us(t), sensor_lat_deg=38.0, sensor_lon_deg=23.7, sensor_true_alt_m=120.0)
    )


def stream(seconds: float, fps: float = 10.0, keyframe_s: float = 1.0) -> bytes:
    """A transport stream of ``seconds`` of numbered noise-free frames, each with its KLV packet."""
    out = io.BytesIO()
    writer = TsWriter(out, SIZE, H264Settings(fps=fps, keyframe_interval_s=keyframe_s))
    rng = np.random.default_rng(1)
    for k in range(round(seconds * fps)):
        image = np.full((SIZE[1], SIZE[0], 3), 40, np.uint8)
        image[:, (4 * k) % SIZE[0]] = 250
        image[: SIZE[1] // 4] = rng.integers(0, 255, (SIZE[1] // 4, SIZE[0], 3), np.uint8)
        writer.write(image, k / fps, klv_at(T0 + timedelta(seconds=k / fps)))
    writer.close()
    return out.getvalue()


def stamp_of(pts: int) -> datetime:
    """The capture time of the stream's unit at ``pts`` (the writer starts at START_PTS at T0)."""
    return T0 + timedelta(seconds=(pts - START_PTS) / CLOCK_RATE)


def units(data: bytes) -> list[VideoUnit | KlvUnit]:
    """Every unit of a stream, in order."""
    reader = TsReader(io.BytesIO(data))
    try:
        return list(reader)
    finally:
        reader.close()


def feed(recorder: object, data: bytes, pts_shift: int = 0) -> None:
    """Offer every unit as the source would (``recorder``: anything with offer_video and offer_klv)."""
    for unit in units(data):
        if unit.pts is None:
            continue
        if isinstance(unit, KlvUnit):
            recorder.offer_klv(unit.data, unit.pts + pts_shift)  # type: ignore[attr-defined]
        else:
            body = bytes(unit.packet)
            dts = unit.packet.dts + pts_shift if unit.packet.dts is not None else None
            pts = unit.pts + pts_shift
            recorder.offer_video(body, pts, dts, starts_stream(body), stamp_of(pts))  # type: ignore[attr-defined]
