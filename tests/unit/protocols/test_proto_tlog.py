"""The .tlog file: written by pymavlink and read here, written here and read by pymavlink, damaged."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from pymavlink import mavutil

from shared.protocols.mavlink_decode import MavlinkTelemetryDecoder
from shared.protocols.mavlink_encode import MavlinkEncoder
from shared.protocols.mavlink_framing import TlogSplitter, TlogWriter
from shared.protocols.reader import read_telemetry_file
from tests.unit.protocols.proto_builders import T0_US, sample, tlog_stream


def test_tlog_written_by_pymavlink_is_read(tmp_path: Path) -> None:
    encoder = MavlinkEncoder()
    raw = tmp_path / "capture.mav"
    raw.write_bytes(b"".join(f for i in range(6) for f in encoder.telemetry_frames(sample(i), 100 * i)))
    connection = mavutil.mavlink_connection(str(raw), notimestamps=True, dialect="common")
    tlog = tmp_path / "flight.tlog"
    connection.setup_logfile(str(tlog))
    received = 0
    while connection.recv_match() is not None:
        received += 1
    connection.logfile.close()
    assert received == 24
    samples, problems = read_telemetry_file(tlog)
    assert problems == []
    assert [s.position.lat for s in samples] == pytest.approx([sample(i).position.lat for i in range(6)], abs=1e-7)
    assert {s.asset for s in samples} == {"flight"}
    # pymavlink stamped the replay with its wall clock (a burst): sample times follow those stamps.
    stamps = [stamp for _, stamp, _ in TlogSplitter().feed(tlog.read_bytes())]
    times = [round(s.sample_time.timestamp() * 1e6) for s in samples]
    assert times == sorted(times)
    assert stamps[0] - 1000 <= times[0] and times[-1] <= stamps[-1]


def test_tlog_written_here_is_read_by_pymavlink(tmp_path: Path) -> None:
    path = tmp_path / "out.tlog"
    encoder = MavlinkEncoder()
    with path.open("wb") as handle:
        writer = TlogWriter(handle)
        for i, frame in enumerate(encoder.telemetry_frames(sample(0), 0)):
            writer.write(frame, T0_US + i * 250_000)
    assert writer.records == 4
    connection = mavutil.mavlink_connection(str(path), dialect="common")
    messages = []
    while (msg := connection.recv_match()) is not None:
        messages.append(msg)
    assert [m.get_type() for m in messages][-1] == "GLOBAL_POSITION_INT"
    assert [m._timestamp for m in messages] == pytest.approx([T0_US / 1e6 + i * 0.25 for i in range(4)])


def test_damaged_tlog_keeps_the_readable_samples() -> None:
    data = tlog_stream(10)
    record_len = len(data) // 10
    damaged = data[: 3 * record_len] + b"\xde\xad\xbe\xef" + data[3 * record_len : -30]
    decoder = MavlinkTelemetryDecoder("uav1")
    samples = decoder.feed_tlog(damaged[:1000]) + decoder.feed_tlog(damaged[1000:])
    decoder.finish()
    assert len(samples) == 9
    messages = [p.message for p in decoder.problems]
    assert messages[0].startswith("not a tlog record; skipped 4 bytes")
    assert decoder.problems[0].offset == 3 * record_len
    assert messages[-1].startswith("truncated record at the end")


def test_splitter_rejects_implausible_time_stamps() -> None:
    splitter = TlogSplitter()
    frame = MavlinkEncoder().attitude(0, yaw_deg=0, pitch_deg=0, roll_deg=0)
    assert splitter.feed((5).to_bytes(8, "big") + frame + T0_US.to_bytes(8, "big") + frame) == [
        (8 + len(frame), T0_US, frame)
    ]
    assert splitter.problems[0].offset == 0


def test_writer_output_equals_the_stream_builder() -> None:
    buffer = io.BytesIO()
    writer = TlogWriter(buffer)
    frame = MavlinkEncoder().attitude(0, yaw_deg=1, pitch_deg=2, roll_deg=3)
    writer.write(frame, T0_US)
    assert buffer.getvalue() == T0_US.to_bytes(8, "big") + frame
