"""``inus ingest-file`` against a real Mosquitto: a recorded video and its telemetry file played as if live."""

from __future__ import annotations

import threading
import time
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
import pytest

from bench.support.polling import wait_until
from services.ingest.ingest_file_cli import run
from shared.bus import BusSettings
from shared.contracts.assets import Availability
from shared.contracts.frames import PoseQuality
from shared.contracts.telemetry import Telemetry
from shared.media.h264 import H264Settings
from shared.media.mpegts import TsWriter
from shared.protocols.dji_srt import SrtRecord
from shared.protocols.dji_srt_write import SrtVariant, write_srt
from shared.protocols.klv_telemetry import telemetry_to_local_set
from shared.protocols.st0601 import encode_local_set
from tests.fixtures.mosquitto import DevBroker
from tests.integration.test_ingest_service import Watcher
from tests.unit.ingest.ingest_media import T0, flight, frame_image, write_tlog, write_video, yaw_error

pytestmark = pytest.mark.broker


def truth_at(truth: list[Telemetry], t: datetime) -> Telemetry:
    """The 100 Hz truth sample nearest ``t``."""
    return truth[round((t - truth[0].sample_time).total_seconds() * 100)]


def test_video_and_tlog_retimed_to_the_wall_clock(
    mqtt_dev_broker: DevBroker, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    start = T0 - timedelta(seconds=1)  # the log starts a second before the video
    write_video(tmp_path / "flight 12.mp4", 25, fps=10.0)
    write_tlog(tmp_path / "flight.tlog", flight("x", 4.0, rate_hz=10.0, start=start, yaw0=176.0, yaw_rate=20.0))
    truth = flight("x", 4.0, rate_hz=100.0, start=start, yaw0=176.0, yaw_rate=20.0)
    watcher = Watcher(mqtt_dev_broker.url).watch("uav9", "rgb")
    before = datetime.now(UTC)
    argv = [str(tmp_path / "flight 12.mp4"), str(tmp_path / "flight.tlog"), "--asset", "uav9", "--offset", "1"]
    argv += ["--hfov", "60", "--analysis-rate", "5"]
    code = run(argv, BusSettings(url=mqtt_dev_broker.url), threading.Event())
    after = datetime.now(UTC)
    err = capsys.readouterr().err
    assert code == 0, err
    assert "starts at 2024-05-01T10:00:00+00:00 (the telemetry's first sample)" in err
    assert "25 frames read" in err
    try:
        assert wait_until(lambda: (s := watcher.latest_status()) is not None and s.state is Availability.OFFLINE)
        with watcher.lock:
            headers = [h for h, _ in watcher.frames]
            telemetry = list(watcher.telemetry)
        refs = [h.frame for h in headers]
        assert [r.seq for r in refs] == list(range(len(refs))) and len(refs) >= 10  # 2.5 s at 5 Hz, a few lost
        shift = refs[0].capture_time - T0  # the first frame is the video's start, moved to now
        assert before < refs[0].capture_time < after
        steps = np.diff([(r.capture_time - refs[0].capture_time).total_seconds() for r in refs])
        assert np.allclose(steps, 0.2 * np.maximum(1, np.round(steps / 0.2)), atol=0.01)  # 5 Hz of the 10 fps
        for ref in refs:
            assert ref.pose is not None and ref.pose_quality is PoseQuality.INTERPOLATED
            want = truth_at(truth, ref.capture_time - shift)
            assert abs(ref.pose.position.lat - want.position.lat) < 1e-7
            assert ref.pose.platform is not None and want.platform is not None
            assert yaw_error(ref.pose.platform.yaw_deg, want.platform.yaw_deg) < 0.2
            assert ref.pose.camera is not None and ref.pose.camera.hfov_deg == pytest.approx(60.0)
        # the log's samples went out as the video passed them, on the same shifted clock
        assert len(telemetry) >= 20
        for sample in telemetry:
            want = truth_at(truth, sample.sample_time - shift)
            assert abs(sample.position.lat - want.position.lat) < 1e-7
            assert abs((sample.sample_time - shift - want.sample_time).total_seconds()) < 1e-3
        assert max(s.sample_time for s in telemetry) <= refs[-1].capture_time + timedelta(seconds=0.2)
    finally:
        watcher.bus.stop()


def write_ts(path: Path, samples: list[Telemetry]) -> None:
    """H.264 and ST 0601 KLV (STANAG 4609) in one transport stream, one packet per frame, by PyAV."""
    settings = H264Settings(fps=10, bitrate_kbps=400, keyframe_interval_s=1.0, vbv_buffer_s=0.5)
    with path.open("wb") as out:
        writer = TsWriter(out, (320, 240), settings)
        for k, sample in enumerate(samples):
            writer.write(frame_image(k), k / 10, encode_local_set(telemetry_to_local_set(sample)))
        writer.close()


def test_klv_inside_the_transport_stream_on_its_recorded_timeline(mqtt_dev_broker: DevBroker, tmp_path: Path) -> None:
    samples = flight("x", 2.9, rate_hz=10.0, yaw0=10.0, yaw_rate=5.0)
    write_ts(tmp_path / "sortie.ts", samples)
    watcher = Watcher(mqtt_dev_broker.url).watch("sortie", "eo")
    argv = [str(tmp_path / "sortie.ts"), "--camera", "eo", "--timeline", "recorded", "--rate", "4"]
    began = time.monotonic()
    assert run(argv, BusSettings(url=mqtt_dev_broker.url), threading.Event()) == 0
    assert time.monotonic() - began < 10.0
    try:
        assert wait_until(lambda: (s := watcher.latest_status()) is not None and s.state is Availability.OFFLINE)
        with watcher.lock:
            refs = [h.frame for h, _ in watcher.frames]
            telemetry = list(watcher.telemetry)
        assert len(refs) >= 8
        by_time = {s.sample_time: s for s in samples}
        for ref in refs:
            sample = by_time[ref.capture_time]  # the frame's own KLV time stamp, to the microsecond
            assert ref.pose is not None and ref.pose_quality is PoseQuality.INTERPOLATED
            assert abs(ref.pose.position.lat - sample.position.lat) < 1e-6
            assert ref.pose.platform is not None and sample.platform is not None
            assert yaw_error(ref.pose.platform.yaw_deg, sample.platform.yaw_deg) < 0.05
        assert telemetry and {s.sample_time for s in telemetry} <= set(by_time)
    finally:
        watcher.bus.stop()


def test_dji_video_and_its_srt_in_the_drones_time_zone(mqtt_dev_broker: DevBroker, tmp_path: Path) -> None:
    clock0 = datetime(2024, 6, 1, 12, 0, 7)  # the drone's local clock (UTC+2) at the first frame
    records = [
        SrtRecord(
            line=0,
            start_s=k / 10,
            end_s=(k + 1) / 10,
            clock=clock0 + timedelta(seconds=k / 10),
            lat=38.0 + k * 1e-5,
            lon=23.0,
            rel_alt_m=50.0,
            abs_alt_m=250.0,
            gimbal_ypr=(100.0 + k, -45.0, 0.0),
        )
        for k in range(20)
    ]
    (tmp_path / "DJI_0042.SRT").write_text(write_srt(records, SrtVariant.BRACKET_GIMBAL))
    write_video(tmp_path / "DJI_0042.MP4", 20, fps=10.0)
    watcher = Watcher(mqtt_dev_broker.url).watch("DJI_0042", "rgb")
    argv = [str(tmp_path / "DJI_0042.MP4"), str(tmp_path / "DJI_0042.SRT"), "--utc-offset", "2"]
    argv += ["--timeline", "recorded", "--fast", "--analysis-rate", "10"]
    assert run(argv, BusSettings(url=mqtt_dev_broker.url), threading.Event()) == 0
    try:
        assert wait_until(lambda: (s := watcher.latest_status()) is not None and s.state is Availability.OFFLINE)
        with watcher.lock:
            refs = [h.frame for h, _ in watcher.frames]
        assert len(refs) >= 5
        start = datetime(2024, 6, 1, 10, 0, 7, tzinfo=UTC)
        for ref in refs:
            k = round((ref.capture_time - start).total_seconds() * 10)
            assert ref.capture_time == start + timedelta(seconds=k / 10)  # frame k is cue k
            assert ref.pose is not None and ref.pose.gimbal is not None
            assert ref.pose.position.lat == pytest.approx(38.0 + k * 1e-5, abs=1e-9)
            assert ref.pose.gimbal.yaw_deg == pytest.approx(100.0 + k, abs=1e-6)
            assert ref.pose.platform is None  # the cues carry no aircraft attitude: unknown, not level
    finally:
        watcher.bus.stop()
