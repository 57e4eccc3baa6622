"""MPEG-TS with H.264 video and a MISB KLV data stream (the STANAG 4609 arrangement), muxed and demuxed by PyAV.

Writing (:class:`TsWriter`): FFmpeg's mpegts muxer carries the KLV as a private data stream registered
``KLVA`` (MISB ST 1402); each KLV packet is written with the PTS of the video frame it describes, and the
precision time stamp inside it (ST 0601 tag 2) says when that frame was captured. The muxer flushes after
every packet and writes the video PES length, so a receiver can hand a frame on as soon as its last byte
arrived. FFmpeg's interleaver always holds back the packet with the latest DTS until another stream catches
up; giving the video a DTS one tick before its PTS makes that the KLV packet, so frames are never held
(the KLV of frame k leaves with frame k + 1; :class:`KlvClock` carries the time across).

Reading (:class:`TsReader`): demuxing without FFmpeg's parsers (``fflags +noparse``): each PES is one unit,
handed on when complete (the H.264 parser would otherwise keep every frame until the next one starts). A
video unit is an Annex B access unit with its PTS; a KLV unit is the PES payload (one or more KLV packets,
cut apart by ``shared.protocols.klv_stream``). PTS are unwrapped past 2^33. Files, byte streams and
:class:`~shared.media.udp.DatagramSource` all read the same way.
"""

from __future__ import annotations

import bisect
import fractions
import logging
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import av
import numpy as np

from shared.media.errors import MediaError, StreamTimeout
from shared.media.h264 import CLOCK_RATE, TIME_BASE, H264Settings, configure_encoder, even_crop, video_frame

logger = logging.getLogger(__name__)

PTS_WRAP = 1 << 33
START_PTS = CLOCK_RATE
"""PTS of a writer's first frame (one second: well clear of zero for DTS below PTS)."""
LIVE_OPTIONS = {"fflags": "+noparse+nofillin", "probesize": "2048", "analyzeduration": "100000"}
"""Demuxer options of a live stream: no parsers (no frame of delay), and a short probe."""
FILE_OPTIONS = {"fflags": "+noparse+nofillin"}
KLV_CODEC = "klv"


class ByteSink(Protocol):
    """Where a muxer writes (a file, ``io.BytesIO``, :class:`~shared.media.udp.DatagramSink`)."""

    def write(self, data: bytes, /) -> int: ...


class ByteSource(Protocol):
    """What a demuxer reads (a file, ``io.BytesIO``, :class:`~shared.media.udp.DatagramSource`)."""

    def read(self, size: int = -1, /) -> bytes: ...


def pts_seconds(pts: int) -> float:
    """A 90 kHz PTS in seconds."""
    return pts / CLOCK_RATE


# --- writing ------------------------------------------------------------------------------------


class TsWriter:
    """Encodes frames as H.264 and muxes them, each with its KLV packet, into one transport stream.

    ``size`` None makes a KLV-only stream (metadata without video, as some sensors send it), written with
    :meth:`write_klv`.
    """

    def __init__(
        self,
        sink: ByteSink | str | Path,
        size: tuple[int, int] | None,
        settings: H264Settings | None = None,
        *,
        klv: bool = True,
    ) -> None:
        if size is None and not klv:
            raise ValueError("a transport stream needs video, KLV or both")
        options = {"flush_packets": "1", "omit_video_pes_length": "0"}
        self._container = av.open(sink, "w", format="mpegts", options=options)
        self._video: av.VideoStream | None = None
        self.size = (size[0] & ~1, size[1] & ~1) if size is not None else None
        try:
            if self.size is not None:
                settings = settings or H264Settings()
                video = self._container.add_stream("libx264", rate=fractions.Fraction(round(settings.fps * 1000), 1000))
                assert isinstance(video, av.VideoStream)
                configure_encoder(video.codec_context, *self.size, settings)
                video.time_base = TIME_BASE
                self._video = video
            self._klv = self._container.add_data_stream(KLV_CODEC) if klv else None
        except Exception:
            self._container.close()
            raise
        self.frames = 0
        self.bytes_video = 0
        self._t0: float | None = None
        self._last_pts = -1
        self._closed = False

    def pts_of(self, t_s: float) -> int:
        """The PTS of something captured at ``t_s`` (seconds on the writer's own timeline; always increasing)."""
        if self._t0 is None:
            self._t0 = t_s
        pts = max(START_PTS + round((t_s - self._t0) * CLOCK_RATE), self._last_pts + 1)
        self._last_pts = pts
        return pts

    def write(self, image: np.ndarray, t_s: float, klv: bytes | None = None, *, keyframe: bool = False) -> int:
        """Encode and mux one frame captured at ``t_s`` and its KLV bytes (same PTS); returns the frame's PTS."""
        if self._closed:
            raise ValueError("the writer is closed")
        if self._video is None:
            raise ValueError("this stream has no video; use write_klv")
        image = even_crop(image)
        if (image.shape[1], image.shape[0]) != self.size:
            raise ValueError(f"frame is {image.shape[1]}x{image.shape[0]}, the stream {self.size}")
        pts = self.pts_of(t_s)
        for packet in self._video.encode(video_frame(image, pts, keyframe=keyframe)):
            self._mux_video(packet)
        if klv is not None:
            self._mux_klv(klv, pts)
        self.frames += 1
        return pts

    def write_klv(self, klv: bytes, t_s: float) -> int:
        """Mux KLV bytes alone at the PTS of ``t_s``; returns the PTS."""
        if self._closed:
            raise ValueError("the writer is closed")
        pts = self.pts_of(t_s)
        self._mux_klv(klv, pts)
        return pts

    def _mux_klv(self, klv: bytes, pts: int) -> None:
        if self._klv is None:
            raise ValueError("this stream has no KLV data stream")
        unit = av.Packet(klv)
        unit.stream = self._klv
        unit.time_base = TIME_BASE
        unit.pts = unit.dts = pts
        self._container.mux(unit)

    def _mux_video(self, packet: av.Packet) -> None:
        packet.time_base = TIME_BASE
        if packet.pts is not None:
            packet.dts = packet.pts - 1  # see the module docstring: the KLV, not the frame, waits
        self.bytes_video += packet.size
        self._container.mux(packet)

    def close(self) -> None:
        """Flush the encoder and end the stream."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._video is not None:
                for packet in self._video.encode(None):
                    self._mux_video(packet)
        finally:
            self._container.close()


# --- reading ------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class VideoUnit:
    """One H.264 access unit (Annex B) with its PTS (90 kHz, unwrapped; None when the PES had none)."""

    packet: av.Packet
    pts: int | None


@dataclass(frozen=True, slots=True)
class KlvUnit:
    """The payload of one KLV PES, its PTS (90 kHz, unwrapped, or None) and its byte position if known."""

    data: bytes
    pts: int | None
    pos: int | None


class _Unwrap:
    """Makes 33-bit PTS monotonic across their wrap (every 26.5 hours)."""

    def __init__(self) -> None:
        self._epoch = 0
        self._last: int | None = None

    def __call__(self, pts: int | None) -> int | None:
        if pts is None:
            return None
        if self._last is not None and pts < self._last - PTS_WRAP // 2:
            self._epoch += PTS_WRAP
        elif self._last is not None and pts > self._last + PTS_WRAP // 2 and self._epoch:
            return pts + self._epoch - PTS_WRAP  # a late packet from before the wrap
        self._last = pts
        return pts + self._epoch


class _Live:
    """A live byte source as the demuxer reads it: with a deadline (bytes that never make a unit, junk or a
    programme that never comes, end in :class:`StreamTimeout` instead of being read for ever), and with the
    source's own end (a timeout, a wake) kept here and shown to the demuxer as a plain end of stream, so
    FFmpeg never has a Python exception in hand; :class:`TsReader` raises it once the demuxer stopped."""

    def __init__(self, source: ByteSource, timeout_s: float) -> None:
        self.source = source
        self.timeout_s = timeout_s
        self.deadline = time.monotonic() + timeout_s
        self.what = "no MPEG-TS programme with a stream"
        self.error: StreamTimeout | EOFError | None = None

    def renew(self, what: str) -> None:
        self.deadline = time.monotonic() + self.timeout_s
        self.what = what

    def read(self, size: int = -1) -> bytes:
        if self.error is not None:
            return b""
        if time.monotonic() > self.deadline:
            self.error = StreamTimeout(f"{self.what} in {self.timeout_s:g} s")
            return b""
        try:
            return self.source.read(size)
        except (StreamTimeout, EOFError) as exc:
            self.error = exc
            return b""


class TsReader:
    """Demuxes a transport stream into :class:`VideoUnit` and :class:`KlvUnit` objects, in stream order.

    ``source``: a path, or a readable binary file object (a file, ``io.BytesIO``, a
    :class:`~shared.media.udp.DatagramSource`). Opening reads the first packets (the PAT and PMT); it raises
    :class:`MediaError` when the bytes are no transport stream, :class:`StreamTimeout` when a live source
    stays silent or sends, for ``timeout_s``, nothing that makes a unit. Iterating raises the same; damaged
    packets inside a stream are skipped by the demuxer.
    """

    def __init__(self, source: ByteSource | str | Path, *, live: bool = False, timeout_s: float = 5.0) -> None:
        self._live: _Live | None = None
        if live and not isinstance(source, str | Path):
            source = self._live = _Live(source, timeout_s)
        target = str(source) if isinstance(source, Path) else source
        options = dict(LIVE_OPTIONS if live else FILE_OPTIONS)
        try:
            self._container = av.open(target, "r", format="mpegts", options=options, buffer_size=32_768)
        except (av.error.FFmpegError, OSError, ValueError) as exc:
            if self._live is not None and self._live.error is not None:
                raise self._live.error from None
            if isinstance(exc, FileNotFoundError):
                raise
            raise MediaError(f"not a readable MPEG transport stream: {exc}") from exc
        self.video_index = {s.index for s in self._container.streams if s.type == "video" and _is_h264(s)}
        self.klv_index = {s.index for s in self._container.streams if s.type == "data" and s.name == KLV_CODEC}
        self.other_streams = len(self._container.streams) - len(self.video_index) - len(self.klv_index)
        self._unwrap = {i: _Unwrap() for i in self.video_index | self.klv_index}
        if self._live is not None:
            self._live.renew("no video or KLV unit")

    def __iter__(self) -> Iterator[VideoUnit | KlvUnit]:
        try:
            for packet in self._container.demux():
                index = packet.stream_index
                if packet.size == 0 or index not in self._unwrap:
                    continue
                pts = self._unwrap[index](packet.pts)
                if self._live is not None:
                    self._live.renew("no video or KLV unit")
                if index in self.video_index:
                    yield VideoUnit(packet, pts)
                else:
                    pos = packet.pos if packet.pos is not None and packet.pos >= 0 else None
                    yield KlvUnit(bytes(packet), pts, pos)
        except (av.error.FFmpegError, OSError) as exc:
            self._raise_live_end()
            raise MediaError(f"transport stream could not be read on: {exc}") from exc
        self._raise_live_end()

    def _raise_live_end(self) -> None:
        """A live source's own end (timeout, wake), which the demuxer saw as the end of the stream."""
        if self._live is not None and self._live.error is not None:
            raise self._live.error

    def klv(self) -> Iterator[KlvUnit]:
        """Only the KLV units (a telemetry reader's view of the stream)."""
        return (unit for unit in self if isinstance(unit, KlvUnit))

    def close(self) -> None:
        """Release the demuxer."""
        self._container.close()


def _is_h264(stream: av.stream.Stream) -> bool:
    context = stream.codec_context
    return context is not None and context.name == "h264"


# --- KLV time for frames --------------------------------------------------------------------------


class KlvClock:
    """Capture times of frames from the precision time stamps of the KLV packets, matched by PTS.

    A frame whose own KLV packet came first takes its time stamp; otherwise the time of the nearest KLV
    packet seen, moved by the PTS difference (the KLV of a frame may trail it, as :class:`TsWriter` sends it,
    or come only every few frames). Without a KLV packet within ``max_gap_s`` of PTS, None.
    """

    def __init__(self, *, max_gap_s: float = 2.0, keep: int = 256) -> None:
        self.max_gap = round(max_gap_s * CLOCK_RATE)
        self.keep = keep
        self._pts: list[int] = []
        self._us: list[int] = []

    def add(self, pts: int, time_us: int) -> None:
        """A KLV packet with this PTS said ``time_us`` (microseconds since 1970, UTC)."""
        i = bisect.bisect_left(self._pts, pts)
        if i < len(self._pts) and self._pts[i] == pts:
            self._us[i] = time_us
            return
        self._pts.insert(i, pts)
        self._us.insert(i, time_us)
        if len(self._pts) > self.keep:
            del self._pts[0]
            del self._us[0]

    def __len__(self) -> int:
        return len(self._pts)

    def time_us(self, pts: int) -> int | None:
        """The capture time (us since 1970) of the frame with this PTS, or None."""
        if not self._pts:
            return None
        i = bisect.bisect_left(self._pts, pts)
        candidates = [j for j in (i - 1, i) if 0 <= j < len(self._pts)]
        j = min(candidates, key=lambda k: abs(self._pts[k] - pts))
        gap = pts - self._pts[j]
        if abs(gap) > self.max_gap:
            return None
        return self._us[j] + round(gap * 1_000_000 / CLOCK_RATE)
