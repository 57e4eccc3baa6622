"""MPEG-TS with H.264 and KLV through PyAV: a stream this test makes, read back frame by frame and KLV by KLV."""

from __future__ import annotations

import io
import random
import threading
from datetime import UTC, datetime, timedelta

import av
import numpy as np
import pytest

from shared.media.errors import MediaError, StreamTimeout
from shared.media.h264 import CLOCK_RATE, H264Decoder, H264Settings, nal_types, starts_stream
from shared.media.mpegts import PTS_WRAP, START_PTS, KlvClock, KlvUnit, TsReader, TsWriter, VideoUnit, _Unwrap
from shared.media.udp import DATAGRAM_BYTES, TS_PACKET_BYTES, DatagramSink, DatagramSource
from shared.protocols.klv_stream import KlvStreamReader
from shared.protocols.sample import to_unix_us
from shared.protocols.st0601 import UasLocalSet, encode_local_set

T0 = datetime(2025, 5, 14, 9, 0, tzinfo=UTC)
SIZE = (320, 240)
SETTINGS = H264Settings(fps=10, bitrate_kbps=400, keyframe_interval_s=1.0, vbv_buffer_s=0.5)


def image(k: int) -> np.ndarray:
    """A frame that says its number: a bright bar at column 12 k."""
    out = np.full((SIZE[1], SIZE[0], 3), 50, np.uint8)
    out[:, (12 * k) % 300 : (12 * k) % 300 + 12] = 230
    return out


def klv_at(k: int) -> bytes:
    """An ST 0601 packet stamped with frame k's capture time (0.1 s apart) and a position that says k."""
    when = T0 + timedelta(seconds=k / 10)
    return encode_local_set(
        UasLocalSet(precision_time_us=to_unix_us(when), sensor_lat_deg=38.0 + k * 1e-4, sensor_lon_deg=23.7)
    )


def make_stream(frames: int = 25) -> bytes:
    out = io.BytesIO()
    writer = TsWriter(out, SIZE, SETTINGS)
    for k in range(frames):
        writer.write(image(k), k / 10, klv_at(k))
    writer.close()
    return out.getvalue()


def read_all(data: bytes) -> list[VideoUnit | KlvUnit]:
    reader = TsReader(io.BytesIO(data))
    try:
        return list(reader)
    finally:
        reader.close()


def test_frames_and_their_klv_come_back_with_the_same_pts() -> None:
    data = make_stream()
    assert len(data) % TS_PACKET_BYTES == 0
    units = read_all(data)
    video = [u for u in units if isinstance(u, VideoUnit)]
    klv = [u for u in units if isinstance(u, KlvUnit)]
    assert len(video) == len(klv) == 25
    assert [u.pts for u in video] == [START_PTS + 9000 * k for k in range(25)] == [u.pts for u in klv]
    decoder = H264Decoder()
    frames = [f for u in video for f in decoder.decode(u.packet)]
    assert len(frames) == 25 and (frames[0].width, frames[0].height) == SIZE
    bars = [int(np.argmax(f.to_ndarray(format="bgr24")[5, :, 0] > 150)) for f in frames]
    assert bars == [(12 * k) % 300 for k in range(25)]
    assert decoder.browser_safe() and decoder.profile == "Constrained Baseline"
    keyframes = [k for k, u in enumerate(video) if starts_stream(bytes(u.packet))]
    assert keyframes == [0, 10, 20]  # SPS and PPS in front of every keyframe, one a second


def test_klv_time_stamps_map_pts_to_capture_time() -> None:
    reader, clock = KlvStreamReader(), KlvClock()
    units = read_all(make_stream(12))
    for unit in units:
        if isinstance(unit, KlvUnit):
            ((_, ls),) = reader.feed(unit.data)
            assert unit.pts is not None and ls.precision_time_us is not None
            clock.add(unit.pts, ls.precision_time_us)
            k = (unit.pts - START_PTS) // 9000
            assert ls.sensor_lat_deg == pytest.approx(38.0 + k * 1e-4, abs=1e-7)
    assert reader.problems == []
    for k in range(12):
        assert clock.time_us(START_PTS + 9000 * k) == to_unix_us(T0 + timedelta(seconds=k / 10))
    # between and beyond packets: the nearest one moved by the PTS difference; too far: unknown
    assert clock.time_us(START_PTS + 4500) == to_unix_us(T0 + timedelta(seconds=0.05))
    assert clock.time_us(START_PTS + 9000 * 11 + CLOCK_RATE) == to_unix_us(T0 + timedelta(seconds=2.1))
    assert clock.time_us(START_PTS + 9000 * 11 + 3 * CLOCK_RATE) is None


def test_a_klv_only_stream() -> None:
    out = io.BytesIO()
    writer = TsWriter(out, None)
    for k in range(3):
        writer.write_klv(klv_at(k), k / 10)
    with pytest.raises(ValueError, match="no video"):
        writer.write(image(0), 1.0)
    writer.close()
    reader = TsReader(io.BytesIO(out.getvalue()))
    units = list(reader.klv())
    assert [u.pts for u in units] == [START_PTS, START_PTS + 9000, START_PTS + 18000]
    assert all(u.pos is not None and u.pos % TS_PACKET_BYTES == 0 for u in units)
    assert reader.video_index == set()
    with pytest.raises(ValueError, match="video, KLV or both"):
        TsWriter(io.BytesIO(), None, klv=False)


def test_damaged_streams_never_stop_the_reader() -> None:
    data = bytearray(make_stream())
    rng = random.Random(4)
    for _ in range(40):  # flip bytes all over (headers, PES, H.264, KLV)
        data[rng.randrange(len(data))] ^= 0xFF
    del data[5000 : 5000 + 3 * TS_PACKET_BYTES + 17]  # and lose packets, off the 188-byte grid
    units = read_all(bytes(data))
    video = [u for u in units if isinstance(u, VideoUnit)]
    assert len(video) >= 15  # most frames survive
    decoder, errors, decoded = H264Decoder(), 0, 0
    for unit in video:
        try:
            decoded += len(decoder.decode(unit.packet))
        except MediaError:
            errors += 1
    assert decoded + errors > 0 and decoder.errors == errors
    reader = KlvStreamReader()
    for unit in units:
        if isinstance(unit, KlvUnit):
            reader.feed(unit.data)
    truncated = encode_local_set(UasLocalSet(precision_time_us=1))[:-5]
    assert reader.feed(truncated) == []  # a truncated packet waits; nothing raises


def test_bytes_that_are_no_transport_stream_are_refused() -> None:
    with pytest.raises(MediaError):
        list(TsReader(io.BytesIO(bytes(range(256)) * 40)))
    with pytest.raises(MediaError):
        TsReader(io.BytesIO(b""))


def test_udp_datagrams_are_whole_packets_and_no_frame_waits_for_the_next() -> None:
    source = DatagramSource("127.0.0.1", 0, timeout_s=3.0)
    sink = DatagramSink(("127.0.0.1", source.port))
    writer = TsWriter(sink, SIZE, SETTINGS)
    allowed = threading.Semaphore(0)
    done = threading.Event()

    def send() -> None:  # frame k is written only once the test allows it
        for k in range(40):
            allowed.acquire()
            if done.is_set():
                break
            writer.write(image(k), k / 10, klv_at(k))
        writer.close()

    sender = threading.Thread(target=send, daemon=True)
    sender.start()
    opened = threading.Event()
    released = [0]

    def feed_the_probe() -> None:  # the demuxer's short probe reads a few frames before it hands out any
        while not opened.wait(0.05):
            released[0] += 1
            allowed.release()

    feeder = threading.Thread(target=feed_the_probe, daemon=True)
    feeder.start()
    reader = TsReader(source, live=True)
    opened.set()
    feeder.join()
    got = 0
    try:
        for unit in reader:
            if isinstance(unit, VideoUnit):
                assert unit.pts == START_PTS + 9000 * got
                got += 1
                if got == released[0]:  # the newest frame written came out: allow one more
                    if got > 12:
                        break
                    released[0] += 1
                    allowed.release()
    finally:
        done.set()
        allowed.release()
        sender.join(5)
        reader.close()
        source.close()
        sink.close()
    # had a frame waited in the muxer or the demuxer for the next one, the reader would have timed out above
    assert got > 12
    assert sink.datagrams > 0 and sink.errors == 0 and sink.bytes % TS_PACKET_BYTES == 0
    assert source.datagrams > 0 and source.bytes <= sink.bytes
    assert sink.bytes / sink.datagrams <= DATAGRAM_BYTES


def test_a_silent_udp_source_times_out_and_a_woken_one_ends() -> None:
    silent = DatagramSource("127.0.0.1", 0, timeout_s=0.3)
    with pytest.raises(StreamTimeout, match="no datagram"):
        TsReader(silent, live=True)
    assert silent.read(10) == b""  # stays at its end afterwards
    silent.close()
    woken = DatagramSource("127.0.0.1", 0, timeout_s=30.0)
    threading.Timer(0.2, woken.wake).start()
    with pytest.raises(EOFError):
        woken.read()
    woken.close()


def test_pts_unwrap_across_33_bits() -> None:
    unwrap = _Unwrap()
    near = PTS_WRAP - 9000
    assert [unwrap(p) for p in (near, near + 4500, 1000, 10000)] == [
        near,
        near + 4500,
        PTS_WRAP + 1000,
        PTS_WRAP + 10000,
    ]
    assert unwrap(near + 6000) == near + 6000  # a late packet from before the wrap
    assert unwrap(None) is None


def test_nal_types_of_an_access_unit() -> None:
    data = make_stream(2)
    first = next(u for u in read_all(data) if isinstance(u, VideoUnit))
    types = nal_types(bytes(first.packet))
    assert {5, 7, 8} <= types  # IDR with SPS and PPS
    assert nal_types(b"\x00\x00\x01\x41\x00\x00\x00\x01\x09\xf0") == frozenset({1, 9})
    assert not starts_stream(b"\x00\x00\x01\x65")


def test_a_stream_with_b_frames_is_not_for_browsers() -> None:
    out = io.BytesIO()
    container = av.open(out, "w", format="mpegts")
    stream = container.add_stream("libx264", rate=10, options={"preset": "ultrafast", "bf": "2"})
    stream.width, stream.height, stream.pix_fmt = SIZE[0], SIZE[1], "yuv420p"
    for k in range(12):
        frame = av.VideoFrame.from_ndarray(image(k), format="bgr24")
        frame.pts = k
        container.mux(stream.encode(frame))
    container.mux(stream.encode(None))
    container.close()
    decoder = H264Decoder()
    for unit in read_all(out.getvalue()):
        if isinstance(unit, VideoUnit):
            decoder.decode(unit.packet)
    assert decoder.frames > 0 and decoder.codec.has_b_frames and not decoder.browser_safe()
