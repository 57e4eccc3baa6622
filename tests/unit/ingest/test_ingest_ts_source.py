"""The MPEG-TS-over-UDP camera source on real sockets: frames timed by their KLV, KLV telemetry, relayable units."""

from __future__ import annotations

import io
import socket
import threading
from datetime import UTC, datetime, timedelta

import numpy as np
import pytest

from services.ingest.assets import MpegTsUdpSource
from services.ingest.sources import Grab, SourceError
from services.ingest.ts_source import CUT_BYTES, TsUdpVideo, whole_units
from shared.contracts.telemetry import Telemetry
from shared.media.h264 import H264Decoder, H264Settings, starts_stream
from shared.media.mpegts import TsReader, TsWriter, VideoUnit
from shared.media.udp import DatagramSink
from shared.protocols.sample import to_unix_us
from shared.protocols.st0601 import UasLocalSet, encode_local_set

T0 = datetime(2025, 5, 14, 9, 0, tzinfo=UTC)
FPS = 20.0
SIZE = (320, 240)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def image(k: int) -> np.ndarray:
    """A frame that says its number: a bright bar at column 10 (k mod 30)."""
    out = np.full((SIZE[1], SIZE[0], 3), 50, np.uint8)
    x = 10 * (k % 30)
    out[:, x : x + 10] = 230
    return out


def index_of(frame: np.ndarray) -> int:
    column = frame[5:15].mean(axis=0) if frame.ndim == 2 else frame[5:15].mean(axis=(0, 2))
    return int(np.argmax(column > 150)) // 10


def klv_at(k: int) -> bytes:
    when = T0 + timedelta(seconds=k / FPS)
    return encode_local_set(
        UasLocalSet(
            precision_time_us=to_unix_us(when),
            sensor_lat_deg=38.0 + k * 1e-5,
            sensor_lon_deg=23.7,
            sensor_true_alt_m=120.0,
            platform_heading_deg=90.0,
            platform_pitch_deg=0.0,
            platform_roll_deg=0.0,
        )
    )


class Sender:
    """Streams numbered frames (with or without KLV) to a UDP port in real time until stopped."""

    def __init__(self, port: int, *, klv: bool = True) -> None:
        self.sink = DatagramSink(("127.0.0.1", port))
        settings = H264Settings(fps=FPS, bitrate_kbps=400, keyframe_interval_s=0.5)
        self.writer = TsWriter(self.sink, SIZE, settings, klv=klv)
        self.klv = klv
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        k = 0
        while not self.stop.wait(1 / FPS):
            self.writer.write(image(k), k / FPS, klv_at(k) if self.klv else None)
            k += 1

    def __enter__(self) -> Sender:
        self.thread.start()
        return self

    def __exit__(self, *_: object) -> None:
        self.stop.set()
        self.thread.join(2)
        self.writer.close()
        self.sink.close()


def read_frames(video: TsUdpVideo, n: int) -> list[Grab]:
    video.open()
    try:
        return [video.read() for _ in range(n)]
    finally:
        video.close()


def test_frames_are_timed_by_their_klv_and_the_klv_is_telemetry() -> None:
    port = free_udp_port()
    samples: list[Telemetry] = []
    video = TsUdpVideo(
        MpegTsUdpSource(kind="mpegts_udp", host="127.0.0.1", port=port), "uav9", on_telemetry=samples.append
    )
    with Sender(port):
        grabs = read_frames(video, 12)
    for grab in grabs:
        k = index_of(grab.image)
        # the bar repeats every 30 frames: the capture time is the frame's own KLV time modulo that
        elapsed = round((grab.capture_time - T0).total_seconds() * FPS)
        assert elapsed % 30 == k
        assert abs((grab.capture_time - T0).total_seconds() * FPS - elapsed) < 0.01
        assert grab.image.shape == (SIZE[1], SIZE[0], 3)
    times = [g.capture_time for g in grabs]
    assert times == sorted(times) and len(set(times)) == len(times)
    assert samples and all(s.asset == "uav9" and s.position.alt_m == pytest.approx(120.0, abs=0.5) for s in samples)
    # baseline H.264 without B-frames: every unit can go to a browser as it is, from a keyframe on
    packets = [g.packet for g in grabs if g.packet is not None]
    assert len(packets) == len(grabs)
    assert [p.is_keyframe for p in packets] == [starts_stream(bytes(p)) for p in packets]
    assert any(p.is_keyframe for p in packets)


def test_a_stream_without_klv_is_timed_by_the_wall_clock_and_thermal_frames_are_grey() -> None:
    port = free_udp_port()
    video = TsUdpVideo(MpegTsUdpSource(kind="mpegts_udp", host="127.0.0.1", port=port), "mast9", grey=True)
    before = datetime.now(UTC)
    with Sender(port, klv=False):
        grabs = read_frames(video, 4)
    assert all(before <= g.capture_time <= datetime.now(UTC) for g in grabs)
    assert all(g.image.ndim == 2 for g in grabs)


def test_a_silent_port_is_a_source_error_and_reopening_works() -> None:
    port = free_udp_port()
    video = TsUdpVideo(MpegTsUdpSource(kind="mpegts_udp", host="127.0.0.1", port=port, timeout_s=0.5), "uav9")
    with pytest.raises(SourceError, match=r"mpegts_udp 127\.0\.0\.1"):
        video.open()
    with Sender(port):
        assert len(read_frames(video, 2)) == 2
    with pytest.raises(SourceError):
        video.read()  # closed


def test_a_frame_the_demuxer_cuts_in_pieces_is_decoded_whole() -> None:
    rng = np.random.default_rng(3)
    buffer = io.BytesIO()
    settings = H264Settings(fps=10, bitrate_kbps=40_000, keyframe_interval_s=1.0)
    writer = TsWriter(buffer, (1280, 720), settings)
    for k in range(4):
        writer.write(rng.integers(0, 255, (720, 1280, 3), dtype=np.uint8), k / 10, klv_at(k))
    writer.close()
    raw = [u for u in TsReader(io.BytesIO(buffer.getvalue())) if isinstance(u, VideoUnit)]
    assert any(u.pts is None for u in raw)  # a keyframe of noise is beyond the demuxer's 200 KiB
    units = [u for u in whole_units(iter(TsReader(io.BytesIO(buffer.getvalue())))) if isinstance(u, VideoUnit)]
    assert [u.pts is not None for u in units] == [True] * 4
    assert units[0].packet.size > CUT_BYTES and starts_stream(bytes(units[0].packet))
    decoder = H264Decoder()
    assert sum(len(decoder.decode(u.packet)) for u in units) == 4 and decoder.errors == 0
