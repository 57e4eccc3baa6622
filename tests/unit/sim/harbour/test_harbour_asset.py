"""The live USV asset's messages: scan header with the reported pose, points, telemetry, and its tick loop."""

from __future__ import annotations

import itertools
import threading
from datetime import UTC, datetime, timedelta
from typing import Any

import numpy as np

from services.sim.harbour import HarbourConfig, HarbourWorld
from services.sim.harbour.asset import UsvAsset, asset_presence, scan_message
from shared.contracts import topics
from shared.contracts.assets import Availability
from shared.contracts.base import Message
from shared.contracts.telemetry import Telemetry
from shared.contracts.usv import LidarScanHeader, decode_scan, encode_scan

EPOCH = datetime(2026, 1, 1, tzinfo=UTC)


class RecordingBus:
    """Keeps what an asset publishes."""

    def __init__(self, stop_after: int | None = None, stop: threading.Event | None = None) -> None:
        self.scans: list[tuple[LidarScanHeader, np.ndarray]] = []
        self.messages: list[tuple[str, Message]] = []
        self.stop_after = stop_after
        self.stop = stop

    def publish_scan(self, header: LidarScanHeader, points: np.ndarray) -> Any:
        self.scans.append((header, points))
        if self.stop is not None and len(self.scans) == self.stop_after:
            self.stop.set()

    def publish(self, topic: str, message: Message, *, qos: int | None = None, retain: bool | None = None) -> Any:
        self.messages.append((topic, message))


def test_scan_message_carries_the_reported_pose_and_decodes() -> None:
    world = HarbourWorld(HarbourConfig(), 1)
    scan = world.pair(0.5).scan_of("usv_b")
    header, points = scan_message(scan, asset="usv_b", sensor="lidar", seq=7, capture_time=EPOCH)
    back, decoded = decode_scan(encode_scan(header, points))
    assert back == header and back.n_points == len(scan.cloud)
    np.testing.assert_array_equal(decoded[:, :3], scan.cloud.xyz)
    np.testing.assert_array_equal(decoded[:, 3], scan.cloud.intensity)
    reported = scan.reported_pose
    assert back.pose.platform is not None and back.pose.platform.yaw_deg == reported.heading_deg
    assert back.pose.position.lat == reported.lat_deg
    assert back.pose.position.lat != scan.true_pose.lat_deg
    assert back.pose.velocity is not None and back.pose.velocity.down == -reported.velocity_enu[2]
    assert back.sensor_height_m == world.config.usvs[1].lidar.mount_height_m


def test_asset_publishes_scans_and_telemetry_each_tick() -> None:
    world = HarbourWorld(HarbourConfig(), 2)
    stop = threading.Event()
    bus = RecordingBus(stop_after=3, stop=stop)
    asset = UsvAsset(world, 0, bus, sensor="lidar", epoch=EPOCH)
    asset.run(stop, rate_hz=50.0)
    assert [h.seq for h, _ in bus.scans] == [0, 1, 2]
    times = [h.capture_time for h, _ in bus.scans]
    assert times[0] == EPOCH and all(b > a for a, b in itertools.pairwise(times))
    assert all((b - a) % timedelta(milliseconds=20) == timedelta(0) for a, b in itertools.pairwise(times))
    assert [t for t, _ in bus.messages] == [topics.telemetry("usv_a")] * 3
    assert all(isinstance(m, Telemetry) and m.asset == "usv_a" for _, m in bus.messages)


def test_presence_says_online_then_offline_for_the_usv() -> None:
    presence = asset_presence("usv_a", "lidar")
    topic, online = presence.online()
    _, offline = presence.offline()
    assert topic == topics.asset_status("usv_a")
    assert online.state == Availability.ONLINE and offline.state == Availability.OFFLINE  # type: ignore[attr-defined]
    assert online.lidars == ["lidar"]  # type: ignore[attr-defined]
