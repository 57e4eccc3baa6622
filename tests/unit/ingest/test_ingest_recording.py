"""Recorded flights: flight logs as asset telemetry files, the video placed on their clock, re-timing."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from pydantic import ValidationError

from services.ingest.alignment import PoseBuffer
from services.ingest.assets import DataFlashTelemetry, FileSource, UlogTelemetry
from services.ingest.ingest_file_cli import asset_name, run
from services.ingest.recording import RecordingError, place, telemetry_source
from services.ingest.sources import FileVideo
from services.ingest.telemetry_sources import FileTelemetry
from shared.contracts.frames import PoseQuality
from shared.media.h264 import H264Settings
from shared.media.mpegts import TsWriter
from shared.protocols.dji_srt import SrtRecord
from shared.protocols.dji_srt_write import SrtVariant, write_srt
from shared.protocols.sample import sample_id, to_unix_us
from shared.protocols.st0601 import UasLocalSet, encode_local_set
from tests.unit.ingest.ingest_media import frame_image, write_video
from tests.unit.protocols.proto_logs import T0, dataflash_log, flight, ulog_log


@pytest.mark.parametrize("kind", ["dataflash", "ulog"])
def test_flight_logs_are_asset_telemetry_files_moved_by_their_offset(tmp_path: Path, kind: str) -> None:
    truth = flight(6.0)
    path = tmp_path / f"log.{kind}"
    path.write_bytes(dataflash_log(truth) if kind == "dataflash" else ulog_log(truth))
    cfg = (
        DataFlashTelemetry(kind="dataflash", path=path, time_offset_s=2.5)
        if kind == "dataflash"
        else UlogTelemetry(kind="ulog", path=path, time_offset_s=2.5)
    )
    poses = PoseBuffer()
    files = FileTelemetry("uav3", cfg, path, poses)
    files.load()
    assert len(files.samples) == len(truth) and len(poses) == len(truth)
    shift = timedelta(seconds=2.5)
    for sample, want in zip(files.samples, truth, strict=True):
        assert abs((sample.sample_time - (want.t + shift)).total_seconds()) < 0.002  # ULog's GPS clock: 1 ms
        assert sample.id == sample_id("uav3", sample.source, sample.sample_time)
        assert sample.position.lat == pytest.approx(want.lat, abs=1e-7)
    aligned = poses.at(truth[3].t + shift)
    assert aligned.quality is PoseQuality.INTERPOLATED and aligned.pose is not None
    assert aligned.pose.platform is not None and aligned.pose.platform.yaw_deg == pytest.approx(truth[3].yaw, abs=0.01)


def test_a_flight_log_places_the_video_at_its_first_sample_plus_the_offset(tmp_path: Path) -> None:
    truth = flight(4.0)
    log = tmp_path / "00000012.BIN"
    log.write_bytes(dataflash_log(truth))
    video = write_video(tmp_path / "clip.mp4", 5)
    recording = place(video, log, offset_s=1.5)
    assert recording.format == "dataflash" and recording.start_from == "the telemetry's first sample"
    assert recording.video_start == truth[0].t + timedelta(seconds=1.5)
    given = datetime(2025, 1, 2, 3, 4, 5, tzinfo=UTC)
    assert place(video, log, video_start=given, offset_s=1.0).video_start == given + timedelta(seconds=1)
    assert isinstance(telemetry_source(log, "dataflash"), DataFlashTelemetry)
    with pytest.raises(RecordingError, match="platform's own"):
        telemetry_source(log, "jsonl")
    junk = tmp_path / "notes.txt"
    junk.write_text("no telemetry here\n")
    with pytest.raises(RecordingError):
        place(video, junk)


def test_srt_cue_time_zero_is_the_first_frame(tmp_path: Path) -> None:
    clock0 = datetime(2024, 6, 1, 12, 0, 7)  # the drone's local clock (UTC+3) at cue time 0
    records = [
        SrtRecord(
            line=0,
            start_s=2.0 + k / 10,
            end_s=2.1 + k / 10,
            clock=clock0 + timedelta(seconds=2.0 + k / 10),
            lat=38.0 + k * 1e-5,
            lon=23.0,
            rel_alt_m=50.0,
            abs_alt_m=250.0,
            gimbal_ypr=(10.0, -45.0, 0.0),
        )
        for k in range(20)
    ]
    srt = tmp_path / "DJI_0042.SRT"
    srt.write_text(write_srt(records, SrtVariant.BRACKET_GIMBAL))
    recording = place(tmp_path / "DJI_0042.MP4", srt, utc_offset_h=3.0)
    assert recording.format == "srt" and recording.start_from == "the SRT cue times"
    assert recording.video_start == datetime(2024, 6, 1, 9, 0, 7, tzinfo=UTC)


def test_a_transport_stream_says_when_its_first_frame_was_captured(tmp_path: Path) -> None:
    settings = H264Settings(fps=10, bitrate_kbps=300, keyframe_interval_s=1.0, vbv_buffer_s=0.5)
    path = tmp_path / "feed.ts"
    first = T0 + timedelta(seconds=0.35)
    with path.open("wb") as out:
        writer = TsWriter(out, (320, 240), settings)
        for k in range(6):
            when = to_unix_us(first + timedelta(seconds=k / 10))
            klv = encode_local_set(UasLocalSet(precision_time_us=when, sensor_lat_deg=38.0, sensor_lon_deg=23.0))
            writer.write(frame_image(k), k / 10, klv if k >= 2 else None)  # the first two frames carry none
        writer.close()
    recording = place(path, path)
    assert recording.format == "mpegts" and recording.start_from == "the KLV time stamp at the first frame"
    assert recording.video_start == first


def test_a_wall_timeline_needs_a_recorded_start_and_plays_once_in_real_time() -> None:
    with pytest.raises(ValidationError, match="give start_time"):
        FileSource(kind="file", path=Path("a.mp4"), timeline="wall")
    with pytest.raises(ValidationError, match="loop off, realtime on, rate 1"):
        FileSource(kind="file", path=Path("a.mp4"), timeline="wall", start_time=T0, rate=2.0)


def test_a_retimed_recording_is_stamped_and_paced_on_the_wall_clock(tmp_path: Path) -> None:
    video = write_video(tmp_path / "clip.mp4", 4, fps=10.0)
    cfg = FileSource(kind="file", path=video, start_time=T0, timeline="wall")
    source = FileVideo(cfg, video)
    now = datetime.now(UTC)
    source.retime(now - T0)
    source.open()
    try:
        grabs = [source.read() for _ in range(4)]
    finally:
        source.close()
    assert [round((g.capture_time - now).total_seconds(), 3) for g in grabs] == [0.0, 0.1, 0.2, 0.3]
    assert datetime.now(UTC) >= now + timedelta(seconds=0.29)  # frame 3 waited for its wall-clock time


def test_ingest_file_refuses_what_it_cannot_play_before_touching_the_bus(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    video = write_video(tmp_path / "Sortie 7 (EO).mp4", 3)
    assert asset_name(video) == "Sortie-7-EO"
    log = tmp_path / "flight.BIN"
    log.write_bytes(dataflash_log(flight(2.0)))
    assert run([str(video), str(log), "--rate", "2"]) == 2  # a rate needs the recorded timeline
    assert "--timeline recorded" in capsys.readouterr().err
    assert run([str(tmp_path / "missing.mp4"), str(log)]) == 2
    assert "no such video file" in capsys.readouterr().err
    junk = tmp_path / "notes.txt"
    junk.write_text("no telemetry here\n")
    assert run([str(video), str(junk)]) == 2
    assert "unrecognised" in capsys.readouterr().err.lower()
    assert run([str(video)]) == 2  # an MP4 carries no KLV
    assert "no KLV telemetry inside; give the video's telemetry file" in capsys.readouterr().err
