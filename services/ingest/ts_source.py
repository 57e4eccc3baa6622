"""A live MPEG transport stream over UDP as a camera source: H.264 decoded, timed and posed by its KLV.

The sender (an ISR drone, a video encoder, the simulated assets) pushes STANAG 4609: H.264 video and a MISB
ST 0601 KLV data stream in one transport stream. Each frame's capture time is the KLV precision time stamp
at its PTS (:class:`~shared.media.mpegts.KlvClock`); a stream without KLV is timed by the wall clock at
arrival. Where the asset's telemetry is the stream's own KLV (``stream_klv``), every KLV sample also goes to
``on_telemetry`` (the pose buffer and the bus). Decoding starts at a keyframe; a stream a browser can take as
it is (baseline H.264, no B-frames) hands out each frame's access unit too, for live video without a second
encoder.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator
from datetime import UTC, datetime
from typing import Protocol

import av

from services.ingest.assets import MpegTsUdpSource
from services.ingest.sources import DecodeError, Grab, SourceError
from shared.contracts.telemetry import Telemetry
from shared.media.errors import MediaError, StreamTimeout
from shared.media.h264 import H264Decoder, starts_stream
from shared.media.mpegts import KlvClock, KlvUnit, TsReader, VideoUnit
from shared.media.udp import DatagramSource
from shared.protocols.klv_stream import KlvStreamReader
from shared.protocols.klv_telemetry import KlvTelemetryDecoder

logger = logging.getLogger(__name__)

OnTelemetry = Callable[[Telemetry], None]


class UnitTap(Protocol):
    """Who also takes every unit as received (the camera's recorder); both calls must return at once."""

    def offer_video(self, data: bytes, pts: int, dts: int | None, keyframe: bool, stamp: datetime | None) -> None:
        """An access unit, whether it starts a stream, and its capture time (None while unknown)."""
        ...

    def offer_klv(self, data: bytes, pts: int) -> None:
        """A KLV unit."""
        ...


CUT_BYTES = 200 * 1024 - 2048
"""FFmpeg's demuxer hands on a PES of unknown length (a video frame over 64 KiB) in pieces of at most 200 KiB,
the rest without a PTS; a unit this large is held until its rest, if any, came."""


def whole_units(units: Iterator[VideoUnit | KlvUnit]) -> Iterator[VideoUnit | KlvUnit]:
    """The demuxer's units, with a large video frame the demuxer cut in pieces joined again."""
    held: VideoUnit | None = None
    for unit in units:
        if isinstance(unit, VideoUnit):
            if held is not None and unit.pts is None:
                held = VideoUnit(av.Packet(bytes(held.packet) + bytes(unit.packet)), held.pts)
                if unit.packet.size < CUT_BYTES:
                    yield held
                    held = None
                continue
            if held is not None:
                yield held
                held = None
            if unit.packet.size >= CUT_BYTES:
                held = unit
                continue
        yield unit
    if held is not None:
        yield held


def _dts(unit: VideoUnit) -> int | None:
    """The unit's DTS on its unwrapped PTS timeline (the PES's DTS - PTS added to the unwrapped PTS)."""
    packet = unit.packet
    if unit.pts is None or packet.dts is None or packet.pts is None:
        return None
    return unit.pts + packet.dts - packet.pts


class TsUdpVideo:
    """Frames of a transport stream received on a UDP port (one reader per open; reopened after a loss)."""

    def __init__(
        self,
        cfg: MpegTsUdpSource,
        asset: str,
        *,
        grey: bool = False,
        on_telemetry: OnTelemetry | None = None,
        tap: UnitTap | None = None,
    ) -> None:
        self.cfg = cfg
        self.asset = asset
        self.grey = grey
        self.on_telemetry = on_telemetry
        self.tap = tap
        where = f"{cfg.group}@{cfg.host}" if cfg.group else cfg.host
        self.description = f"mpegts_udp {where}:{cfg.port}"
        self.telemetry = KlvTelemetryDecoder(asset)
        self.frames = 0
        self.relayable = 0
        self._source: DatagramSource | None = None
        self._reader: TsReader | None = None
        self._units: Iterator[VideoUnit | KlvUnit] | None = None
        self._decoder = H264Decoder()
        self._klv = KlvStreamReader()
        self._clock = KlvClock()
        self._started = False
        self._problems = 0

    def open(self) -> None:
        """Listen and read the stream's programme; raises :class:`SourceError` when none comes in time."""
        self.close()
        cfg = self.cfg
        try:
            source = DatagramSource(cfg.host, cfg.port, group=cfg.group, timeout_s=cfg.timeout_s)
        except OSError as exc:
            raise SourceError(f"{self.description}: cannot listen: {exc.strerror or exc}") from exc
        self._source = source
        try:
            self._reader = TsReader(source, live=True, timeout_s=cfg.timeout_s)
        except (StreamTimeout, EOFError, MediaError) as exc:
            self.close()
            raise SourceError(f"{self.description}: {exc}") from exc
        self._units = whole_units(iter(self._reader))
        self._decoder = H264Decoder()
        self._klv = KlvStreamReader()
        self._clock = KlvClock()
        self._started = False

    def read(self) -> Grab:
        """The next decoded frame; KLV units on the way set the clock (and feed the telemetry)."""
        if self._units is None or self._reader is None:
            raise SourceError("not open")
        while True:
            unit = self._next()
            if isinstance(unit, KlvUnit):
                self._on_klv(unit)
                if self.tap is not None and unit.pts is not None:
                    self.tap.offer_klv(unit.data, unit.pts)
                continue
            data = bytes(unit.packet)
            keyframe = starts_stream(data)
            if self.tap is not None and unit.pts is not None:
                self.tap.offer_video(data, unit.pts, _dts(unit), keyframe, self._stamp(unit.pts))
            grab = self._decode(unit, data, keyframe)
            if grab is not None:
                return grab

    def _next(self) -> VideoUnit | KlvUnit:
        assert self._units is not None
        try:
            return next(self._units)
        except StopIteration:
            raise SourceError(f"{self.description}: the stream ended") from None
        except (StreamTimeout, MediaError) as exc:
            raise SourceError(f"{self.description}: {exc}") from exc
        except EOFError:
            raise SourceError(f"{self.description}: stopped") from None

    def _on_klv(self, unit: KlvUnit) -> None:
        for offset, ls in self._klv.feed(unit.data):
            if ls.precision_time_us is not None and unit.pts is not None:
                self._clock.add(unit.pts, ls.precision_time_us)
            if self.on_telemetry is not None:
                sample = self.telemetry.push(ls, offset=offset)
                if sample is not None:
                    self.on_telemetry(sample)
        problems = self._klv.problems + self.telemetry.problems
        for problem in problems[self._problems :]:
            logger.warning("%s KLV: %s", self.asset, problem)
        self._problems = len(problems)

    def _decode(self, unit: VideoUnit, data: bytes, keyframe: bool) -> Grab | None:
        if not self._started:
            if not keyframe:
                return None  # a receiver that joins mid-stream waits for a keyframe
            self._started = True
        try:
            frames = self._decoder.decode(unit.packet)
        except MediaError as exc:
            raise DecodeError(f"{self.description}: {exc}") from exc
        if not frames:
            return None
        stamp = self._stamp(unit.pts)
        if stamp is None:
            return None
        image = frames[-1].to_ndarray(format="gray" if self.grey else "bgr24")
        self.frames += 1
        packet = None
        if self._decoder.browser_safe():
            packet = unit.packet
            packet.is_keyframe = keyframe
            self.relayable += 1
        return Grab(image, stamp, packet)

    def _stamp(self, pts: int | None) -> datetime | None:
        """The capture time: by the KLV clock where the stream has KLV (None until its first time stamp)."""
        assert self._reader is not None
        if not self._reader.klv_index:
            return datetime.now(UTC)
        us = self._clock.time_us(pts) if pts is not None else None
        return datetime.fromtimestamp(us / 1e6, UTC) if us is not None else None

    def close(self) -> None:
        """Release the demuxer and the socket."""
        if self._reader is not None:
            self._reader.close()
            self._reader = None
        if self._source is not None:
            self._source.close()
            self._source = None
        self._units = None

    def wake(self) -> None:
        """End a blocked read soon."""
        if self._source is not None:
            self._source.wake()
