"""Remuxing already-encoded H.264 and KLV units into new containers, without decoding or encoding.

:class:`TsRemuxer` writes MPEG-TS with the video and a KLV data stream (the STANAG 4609 arrangement of
:class:`~shared.media.mpegts.TsWriter`), :class:`Mp4Remuxer` writes MP4 with the video alone (MP4 has no
place a STANAG 4609 reader looks for KLV). Each unit is written with the 90 kHz PTS (and DTS) it is given;
the caller rebases them. FFmpeg's muxers take Annex B access units as received (MP4 takes its ``avcC`` from
the first keyframe's SPS and PPS).
"""

from __future__ import annotations

import logging
from pathlib import Path

import av

from shared.media.h264 import TIME_BASE
from shared.media.mpegts import KLV_CODEC, ByteSink

logger = logging.getLogger(__name__)


class _Remuxer:
    """Common muxing: per-stream monotonic DTS and packet stamping."""

    def __init__(self, container: av.container.OutputContainer, video: av.VideoStream) -> None:
        self._container = container
        self._video = video
        self._last_dts: dict[int, int] = {}
        self.video_units = 0
        self._closed = False

    def _mux(self, packet: av.Packet, stream: av.stream.Stream, pts: int, dts: int) -> None:
        if self._closed:
            raise ValueError("the remuxer is closed")
        last = self._last_dts.get(stream.index)
        if last is not None and dts <= last:
            dts = last + 1
        dts = min(dts, pts)
        self._last_dts[stream.index] = dts
        packet.stream = stream
        packet.time_base = TIME_BASE
        packet.pts, packet.dts = pts, dts
        self._container.mux(packet)

    def video(self, data: bytes, pts: int, dts: int | None = None, *, keyframe: bool = False) -> None:
        """Mux one Annex B access unit at ``pts`` (``dts``: its decode time, default one tick before)."""
        packet = av.Packet(data)
        packet.is_keyframe = keyframe
        self._mux(packet, self._video, pts, pts - 1 if dts is None else dts)
        self.video_units += 1

    def close(self) -> None:
        """Write the container's trailer and release it."""
        if self._closed:
            return
        self._closed = True
        self._container.close()


class TsRemuxer(_Remuxer):
    """H.264 access units and KLV units into one MPEG transport stream."""

    def __init__(self, sink: ByteSink | str | Path, *, fps: float = 30.0) -> None:
        target = str(sink) if isinstance(sink, Path) else sink
        container = av.open(target, "w", format="mpegts", options={"omit_video_pes_length": "0"})
        try:
            video = container.add_stream("h264", rate=round(fps))
            assert isinstance(video, av.VideoStream)
            video.time_base = TIME_BASE
            self._klv = container.add_data_stream(KLV_CODEC)
        except Exception:
            container.close()
            raise
        super().__init__(container, video)
        self.klv_units = 0

    def klv(self, data: bytes, pts: int) -> None:
        """Mux one KLV unit (one or more ST 0601 packets) at the PTS of the frame it describes."""
        self._mux(av.Packet(data), self._klv, pts, pts)
        self.klv_units += 1


class Mp4Remuxer(_Remuxer):
    """H.264 access units into an MP4 file (``width`` x ``height``: the coded size, for the track header)."""

    def __init__(self, sink: ByteSink | str | Path, width: int, height: int, *, fps: float = 30.0) -> None:
        target = str(sink) if isinstance(sink, Path) else sink
        container = av.open(target, "w", format="mp4")
        try:
            video = container.add_stream("h264", rate=round(fps))
            assert isinstance(video, av.VideoStream)
            video.codec_context.width, video.codec_context.height = width, height
            video.time_base = TIME_BASE
        except Exception:
            container.close()
            raise
        super().__init__(container, video)
