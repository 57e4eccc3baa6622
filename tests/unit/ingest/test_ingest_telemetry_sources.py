"""Live telemetry over UDP from real protocol bytes (MAVLink, raw KLV, KLV in MPEG-TS), and file replay."""

from __future__ import annotations

import socket
import time
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest

from services.ingest.alignment import PoseBuffer
from services.ingest.assets import KlvUdpTelemetry, MavlinkUdpTelemetry, TlogTelemetry
from services.ingest.telemetry_sources import FileTelemetry, UdpTelemetry
from services.stack.servers import free_port
from shared.contracts.frames import PoseQuality
from shared.contracts.telemetry import Telemetry
from shared.protocols.klv_telemetry import telemetry_to_local_set
from shared.protocols.mavlink_encode import MavlinkEncoder
from shared.protocols.mpegts_mux import TsKlvMuxer
from shared.protocols.st0601 import encode_local_set
from tests.unit.ingest.ingest_media import T0, flight, write_tlog


def run_udp(cfg: MavlinkUdpTelemetry | KlvUdpTelemetry, datagrams: list[bytes]) -> tuple[PoseBuffer, list[Telemetry]]:
    poses = PoseBuffer()
    published: list[Telemetry] = []
    source = UdpTelemetry("uav1", cfg, poses, published.append)
    source.start()
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for data in datagrams:
            sender.sendto(data, ("127.0.0.1", source.port))
            time.sleep(0.002)
        deadline = time.monotonic() + 3
        while source.datagrams < len(datagrams) and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.05)
    finally:
        sender.close()
        source.stop()
    return poses, published


def test_mavlink_datagrams_become_live_samples() -> None:
    now = datetime.now(UTC).replace(microsecond=0)
    samples = flight("uav1", 1.0, rate_hz=10.0, start=now)
    encoder = MavlinkEncoder(system_id=1)
    datagrams = [f for k, s in enumerate(samples) for f in encoder.telemetry_frames(s, 100 * k)]
    poses, published = run_udp(MavlinkUdpTelemetry(kind="mavlink_udp", host="127.0.0.1", port=free_port()), datagrams)
    assert len(published) == len(samples) and len(poses) == len(samples)
    assert all(p.source.value == "mavlink" and p.asset == "uav1" for p in published)
    assert published[-1].position.lat == pytest.approx(samples[-1].position.lat, abs=1e-7)
    newest = poses.newest
    assert newest is not None
    aligned = poses.at(newest.sample_time - timedelta(milliseconds=50))
    assert aligned.quality is PoseQuality.INTERPOLATED


@pytest.mark.parametrize("container", ["klv", "mpegts"])
def test_klv_datagrams_raw_or_in_mpegts(container: str) -> None:
    samples = flight("uav1", 0.5, rate_hz=10.0)
    packets = [encode_local_set(telemetry_to_local_set(s)) for s in samples]
    if container == "mpegts":
        muxer = TsKlvMuxer()
        datagrams = [muxer.mux([(k * 9000, p)]) for k, p in enumerate(packets)]
    else:
        datagrams = packets
    cfg = KlvUdpTelemetry(kind="klv_udp", host="127.0.0.1", port=free_port(), container=container)
    poses, published = run_udp(cfg, datagrams)
    assert [p.sample_time for p in published] == [s.sample_time for s in samples]
    assert published[2].source.value == "klv"
    assert published[2].position.lat == pytest.approx(samples[2].position.lat, abs=1e-6)
    assert len(poses) == len(samples)


def test_file_telemetry_replays_as_capture_time_passes(tmp_path: Path) -> None:
    path = write_tlog(tmp_path / "f.tlog", flight("uav1", 2.0, rate_hz=5.0))
    poses = PoseBuffer(max_samples=4)
    source = FileTelemetry("uav1", TlogTelemetry(kind="tlog", path=path), path, poses)
    source.load()
    assert len(poses) == 11  # the buffer grew to hold the whole file
    out: list[Telemetry] = []
    assert source.replay_until(T0 + timedelta(seconds=0.5), out.append) == 3
    assert source.replay_until(T0 + timedelta(seconds=0.5), out.append) == 0
    assert source.replay_until(T0 + timedelta(seconds=1.0), out.append) == 3
    assert source.replay_until(T0, out.append) == 1  # the recording looped: replay again from the start
    assert [s.sample_time for s in out][:3] == [T0 + timedelta(seconds=0.2 * k) for k in range(3)]
