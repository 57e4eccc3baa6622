"""A streaming simulated asset on a real UDP socket: H.264 in MPEG-TS with one ST 0601 packet per frame, nothing
on the bus but command acks."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest
from pydantic import ValidationError

from services.sim.world.asset import CameraAsset, WorldAssetSettings, cameras_of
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
        asset.stream_frame("thermal", t)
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
