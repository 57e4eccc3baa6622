"""The live camera asset against a recording bus: frames with capture time and pose, telemetry, acks."""

from __future__ import annotations

import socket
from datetime import UTC, datetime, timedelta
from typing import Any

import cv2
import numpy as np
import pytest

from services.sim.world.asset import CameraAsset, WorldAssetSettings, asset_presence, cameras_of
from services.sim.world.scene import World
from shared.bus import Delivery
from shared.contracts import topics
from shared.contracts.assets import AssetStatus, Availability
from shared.contracts.commands import AckStatus, CommandAck, GeoTarget, PointCommand, ZoomCommand
from shared.contracts.frames import FrameHeader, PoseQuality, decode_frame, encode_frame
from shared.contracts.telemetry import Telemetry
from shared.geometry.projection import world_to_pixel
from shared.protocols.mavlink_decode import MavlinkTelemetryDecoder

EPOCH = datetime(2025, 5, 14, 9, 0, tzinfo=UTC)


class RecordingBus:
    """Keeps what the asset publishes."""

    def __init__(self) -> None:
        self.frames: list[tuple[FrameHeader, bytes]] = []
        self.messages: list[tuple[str, Any]] = []

    def publish_frame(self, header: FrameHeader, image: bytes) -> None:
        self.frames.append(decode_frame(encode_frame(header, image)))

    def publish(self, topic: str, message: Any, *, qos: int | None = None, retain: bool | None = None) -> None:
        topics.parse(topics.validate_publish_topic(topic))
        self.messages.append((topic, message))


def _delivery(topic: str, message: Any) -> Delivery:
    return Delivery(
        topic=topic, parsed=topics.parse(topic), message=message, data=None, retained=False, received_at=0.0
    )


@pytest.fixture
def uav_asset(small_world: World) -> tuple[CameraAsset, RecordingBus]:
    bus = RecordingBus()
    settings = WorldAssetSettings(asset="uav1", seed=small_world.cfg.seed)
    return CameraAsset(small_world, cameras_of("uav1"), bus, settings, EPOCH), bus


def test_frame_has_capture_time_pose_and_jpeg(uav_asset: tuple[CameraAsset, RecordingBus]) -> None:
    asset, bus = uav_asset
    header = asset.publish_frame("rgb", 4.2)
    ((got, image),) = bus.frames
    assert got == header
    ref = got.frame
    assert ref.capture_time == EPOCH + timedelta(seconds=4.2) and ref.seq == 0
    assert ref.pose is not None and ref.pose_quality is PoseQuality.INTERPOLATED
    decoded = cv2.imdecode(np.frombuffer(image, np.uint8), cv2.IMREAD_COLOR)
    assert decoded is not None and decoded.shape == (ref.height, ref.width, 3)
    truth = asset.primary.rig.view_at(4.2).platform
    assert abs(ref.pose.position.lat - truth.lat) < 1e-6 and abs(ref.pose.position.alt_m - truth.h) < 0.05


def test_telemetry_and_status(uav_asset: tuple[CameraAsset, RecordingBus]) -> None:
    asset, bus = uav_asset
    for k in range(3):
        asset.publish_telemetry(k)
    asset.publish_status()
    tel = [m for t, m in bus.messages if t == topics.telemetry("uav1")]
    assert len(tel) == 3 and all(isinstance(m, Telemetry) for m in tel)
    assert tel[1].sample_time == EPOCH + timedelta(seconds=0.1)
    status = [m for t, m in bus.messages if t == topics.asset_status("uav1")][-1]
    assert status.state is Availability.ONLINE and status.cameras[0].width == 1280
    _, will = asset_presence(cameras_of("mast1")).offline()
    assert isinstance(will, AssetStatus) and will.state is Availability.OFFLINE


def test_zoom_and_point_commands_are_applied_and_acked(
    small_world: World, uav_asset: tuple[CameraAsset, RecordingBus]
) -> None:
    asset, bus = uav_asset
    zoom = ZoomCommand(asset="uav1", camera="rgb", issued_by="officer", zoom=50.0)
    asset.on_command(_delivery(topics.command("uav1", "rgb", "zoom"), zoom))
    assert asset.primary.rig.zoom == asset.primary.cam.spec.zoom_max
    target = small_world.state_at(0.0).actors[0]
    point = PointCommand(
        asset="uav1", camera="rgb", issued_by="officer", location=GeoTarget(lat=target.lat, lon=target.lon)
    )
    asset.on_command(_delivery(topics.command("uav1", "rgb", "point"), point))
    view = asset.primary.rig.view_at(1.0)
    px, ok = world_to_pixel(view.pose, view.intrinsics, target.lat, target.lon, target.h)
    assert ok[0] and np.allclose(px[0], [view.intrinsics.cx, view.intrinsics.cy], atol=1e-3)
    acks = [m for t, m in bus.messages if t == topics.command_ack("uav1", "rgb")]
    assert [a.command_id for a in acks] == [zoom.id, point.id]
    assert all(isinstance(a, CommandAck) and a.status is AckStatus.DONE for a in acks)
    assert acks[0].reason is not None  # zoom was limited
    wrong = ZoomCommand(asset="uav1", camera="ir", issued_by="officer", zoom=2.0)
    asset.on_command(_delivery(topics.command("uav1", "ir", "zoom"), wrong))
    rejected = next(m for t, m in bus.messages if t == topics.command_ack("uav1", "ir"))
    assert rejected.status is AckStatus.REJECTED


def test_unknown_asset_is_refused() -> None:
    with pytest.raises(KeyError):
        cameras_of("nope")


def test_raw_mavlink_goes_out_over_udp(small_world: World) -> None:
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(2.0)
    port = rx.getsockname()[1]
    settings = WorldAssetSettings(asset="uav1", seed=small_world.cfg.seed, mavlink_udp=f"127.0.0.1:{port}")
    asset = CameraAsset(small_world, cameras_of("uav1"), RecordingBus(), settings, EPOCH)
    sent = [asset.publish_telemetry(k) for k in range(3)]
    decoder = MavlinkTelemetryDecoder("uav1")
    decoded = []
    with rx:
        while len(decoded) < 3:
            data, _ = rx.recvfrom(4096)
            decoded += decoder.feed_datagram(data, datetime.now(UTC))
    msl = sent[-1].reported.h - small_world.cfg.geoid_undulation_m
    assert abs(decoded[-1].position.lat - sent[-1].reported.lat) < 1e-6
    assert abs(decoded[-1].position.alt_m - msl) < 0.01
