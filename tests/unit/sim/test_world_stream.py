"""A streaming simulated asset on a real UDP socket: H.264 in MPEG-TS with one ST 0601 packet per frame, nothing
on the bus but command acks."""

from __future__ import annotations

import threading
import time
from datetime import UTC, datetime, timedelta

import pytest
from pydantic import ValidationError

from services.sim.world.asset import CameraAsset, WorldAssetSettings, cameras_of
from services.sim.world.pacing import RenderLead
from services.sim.world.scene import World
from shared.media.errors import StreamTimeout
from shared.media.h264 import H264Decoder
from shared.media.mpegts import KlvUnit, TsReader, VideoUnit
from shared.media.udp import DatagramSource
from shared.protocols.klv_stream import KlvStreamReader
from shared.protocols.sample import to_unix_us
from tests.unit.sim.test_world_asset import RecordingBus

EPOCH = datetime(2025, 5, 14, 9, 0, tzinfo=UTC)


def test_stream_output_needs_an_address() -> None:
    with pytest.raises(ValidationError, match="video_udp"):
        WorldAssetSettings(asset="mast1", output="stream")


def test_the_mast_streams_h264_with_its_pose_in_klv_and_publishes_nothing(small_world: World) -> None:
    receiver = DatagramSource("127.0.0.1", 0, timeout_s=1.0)
    settings = WorldAssetSettings(
        asset="mast1", seed=small_world.cfg.seed, output="stream", video_udp=f"127.0.0.1:{receiver.port}"
    )
    bus = RecordingBus()
    asset = CameraAsset(small_world, cameras_of("mast1"), bus, settings, EPOCH)
    fps = asset.sims["thermal"].cam.spec.fps
    times = [3.0 + k / fps for k in range(6)]
    for t in times:
        asset.send_frame("thermal", asset.render_for_stream("thermal", t))
    asset.publish_telemetry(30)
    asset.close()
    assert bus.frames == [] and bus.messages == []  # ingest publishes what the stream carries

    reader = TsReader(receiver, live=True, timeout_s=1.0)
    decoder, klv = H264Decoder(), KlvStreamReader()
    pictures, stamps = [], []
    with pytest.raises(StreamTimeout):
        for unit in reader:
            if isinstance(unit, VideoUnit):
                pictures += decoder.decode(unit.packet)
            elif isinstance(unit, KlvUnit):
                stamps += [ls for _, ls in klv.feed(unit.data)]
    reader.close()
    receiver.close()
    assert len(pictures) == len(times)
    assert (pictures[0].width, pictures[0].height) == (640, 512)
    assert decoder.browser_safe()
    assert [ls.precision_time_us for ls in stamps] == [to_unix_us(EPOCH + timedelta(seconds=t)) for t in times]
    mast = asset.sims["thermal"].telemetry.sample(30).reported
    first = stamps[0]
    assert first.sensor_lat_deg == pytest.approx(mast.lat, abs=1e-6)
    assert first.sensor_lon_deg == pytest.approx(mast.lon, abs=1e-6)
    assert first.sensor_true_alt_m == pytest.approx(mast.h - small_world.cfg.geoid_undulation_m, abs=0.5)
    assert first.sensor_hfov_deg == pytest.approx(32.0, abs=0.1)


def test_the_render_lead_follows_render_times_and_stays_within_a_frame_period() -> None:
    lead = RenderLead({"rgb": 10.0, "thermal": 25.0})
    assert lead.of("rgb") == 0.0  # nothing measured yet: draw at the capture time
    lead.took("rgb", 0.04)
    assert lead.of("rgb") == pytest.approx(1.25 * 0.04)
    for _ in range(50):
        lead.took("rgb", 0.02)
    assert lead.of("rgb") == pytest.approx(1.25 * 0.02, rel=0.01)
    lead.took("thermal", 0.5)
    assert lead.of("thermal") == pytest.approx(1 / 25)  # at most one frame ahead


def test_a_running_camera_draws_ahead_but_sends_no_frame_before_its_capture_time(small_world: World) -> None:
    receiver = DatagramSource("127.0.0.1", 0, timeout_s=2.0)
    settings = WorldAssetSettings(
        asset="mast1", seed=small_world.cfg.seed, output="stream", video_udp=f"127.0.0.1:{receiver.port}"
    )
    asset = CameraAsset(small_world, cameras_of("mast1"), RecordingBus(), settings, EPOCH)
    stop = threading.Event()
    runner = threading.Thread(target=asset.run, args=(stop,), daemon=True)
    runner.start()
    arrived: dict[int, float] = {}  # a frame's PTS: the wall clock when it came
    captured: dict[int, float] = {}  # a frame's PTS: the capture time its KLV packet says
    reader = TsReader(receiver, live=True, timeout_s=2.0)
    klv = KlvStreamReader()
    try:
        for unit in reader:
            if unit.pts is None:
                continue
            if isinstance(unit, VideoUnit):
                arrived[unit.pts] = time.time()
            elif isinstance(unit, KlvUnit):
                captured.update((unit.pts, ls.precision_time_us / 1e6) for _, ls in klv.feed(unit.data))
            if len(captured.keys() & arrived.keys()) >= 6:
                break
    finally:
        stop.set()
        runner.join(10)
        reader.close()
        receiver.close()
        asset.close()
    both = sorted(captured.keys() & arrived.keys())
    assert len(both) >= 6
    assert all(arrived[pts] >= captured[pts] - 0.002 for pts in both), [(arrived[p], captured[p]) for p in both]


def test_cameras_given_one_epoch_show_the_world_at_one_time_whenever_they_started(small_world: World) -> None:
    """Two simulated assets started apart agree on world time: an actor is at one place at one instant in both."""
    epoch = datetime.now(UTC) - timedelta(hours=5, seconds=0.25)
    seen: list[tuple[float, float]] = []  # (world time of a frame, its capture time minus the epoch)
    for asset_name in ("mast1", "uav1"):
        bus = RecordingBus()
        settings = WorldAssetSettings(asset=asset_name, seed=small_world.cfg.seed, epoch=epoch)
        asset = CameraAsset(small_world, cameras_of(asset_name), bus, settings, EPOCH)
        stop = threading.Event()
        runner = threading.Thread(target=asset.run, args=(stop,), daemon=True)
        runner.start()
        time.sleep(0.6)
        stop.set()
        runner.join(10)
        assert bus.frames, f"{asset_name} published no frame"
        header = bus.frames[-1][0]
        world_t = (datetime.now(UTC) - epoch).total_seconds()
        seen.append((world_t, (header.frame.capture_time - epoch).total_seconds()))
        time.sleep(0.3)  # the second asset starts later
    for world_t, since_epoch in seen:
        assert world_t - 2.0 < since_epoch <= world_t  # the frame is of the world's time now, not of its own start
    assert seen[0][1] > 5 * 3600
