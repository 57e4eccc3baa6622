"""Live simulated USVs on the bus: retained asset status, telemetry and LiDAR scans at the scan rate."""

from __future__ import annotations

import logging
import signal
import threading
import time
from datetime import UTC, datetime, timedelta
from typing import Protocol

import numpy as np
import paho.mqtt.client as mqtt
from numpy.typing import NDArray
from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from services.sim.harbour.config import HarbourConfig, SeaConfig, SeaState
from services.sim.harbour.records import Pose, Scan
from services.sim.harbour.world import HarbourWorld
from shared.bus import Bus, BusSettings
from shared.bus.presence import Presence
from shared.contracts import topics
from shared.contracts.assets import AssetKind, AssetStatus, Availability
from shared.contracts.base import Message
from shared.contracts.common import Attitude, GeoPosition, VelocityNED
from shared.contracts.common import Pose as WirePose
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.contracts.usv import LidarScanHeader
from shared.runtime import settings_or_exit

logger = logging.getLogger(__name__)

SERVICE = "sim-harbour"


class HarbourAssetSettings(BaseSettings):
    """Which simulated USVs to run and how (environment prefix ``INUS_SIM_HARBOUR_``)."""

    model_config = SettingsConfigDict(env_prefix="INUS_SIM_HARBOUR_", extra="forbid")

    seed: int = Field(0, ge=0, title="Seed of the harbour scene")
    sea_state: SeaState = Field(SeaState.CALM, title="Sea state")
    usvs: tuple[str, ...] = Field(("usv_a", "usv_b"), min_length=1, max_length=2, title="Names of the USVs to run")
    sensor: str = Field("lidar", pattern=r"^[A-Za-z0-9_-]{1,64}$", title="LiDAR sensor name in the topics")
    scan_rate_hz: float = Field(10.0, gt=0, le=50, title="LiDAR revolutions per second")


class ScanPublisher(Protocol):
    """What an asset needs of the bus."""

    def publish_scan(self, header: LidarScanHeader, points: np.ndarray) -> mqtt.MQTTMessageInfo: ...

    def publish(
        self, topic: str, message: Message, *, qos: int | None = None, retain: bool | None = None
    ) -> mqtt.MQTTMessageInfo: ...


def wire_pose(pose: Pose) -> WirePose:
    """A simulator pose as the contracts carry it (velocity turned from ENU to NED)."""
    east, north, up = pose.velocity_enu
    return WirePose(
        position=GeoPosition(lat=pose.lat_deg, lon=pose.lon_deg, alt_m=pose.alt_m),
        platform=Attitude(yaw_deg=pose.heading_deg, pitch_deg=pose.pitch_deg, roll_deg=pose.roll_deg),
        velocity=VelocityNED(north=north, east=east, down=-up),
    )


def scan_message(
    scan: Scan, *, asset: str, sensor: str, seq: int, capture_time: datetime
) -> tuple[LidarScanHeader, NDArray[np.float32]]:
    """Header (with the reported pose, never the true one) and (N, 4) x, y, z, intensity points of a scan."""
    cloud = scan.cloud
    intensity = cloud.intensity if cloud.intensity is not None else np.zeros(len(cloud), dtype=np.float32)
    points = np.column_stack([cloud.xyz, intensity]).astype(np.float32)
    header = LidarScanHeader(
        asset=asset,
        sensor=sensor,
        seq=seq,
        capture_time=capture_time,
        pose=wire_pose(scan.reported_pose),
        sensor_height_m=float(scan.body_to_sensor[2, 3]),
        n_points=points.shape[0],
        fields="xyzi",
    )
    return header, points


def telemetry_message(scan: Scan, *, asset: str, capture_time: datetime) -> Telemetry:
    """The USV's reported GNSS/IMU sample at a scan."""
    pose = wire_pose(scan.reported_pose)
    return Telemetry(
        asset=asset,
        sample_time=capture_time,
        source=TelemetrySource.SIM,
        position=pose.position,
        platform=pose.platform,
        velocity=pose.velocity,
    )


def asset_presence(asset: str, sensor: str) -> Presence:
    """Retained online status of a simulated USV, and its offline last will."""

    def status(state: Availability, reason: str | None) -> AssetStatus:
        return AssetStatus(asset=asset, kind=AssetKind.USV, state=state, lidars=[sensor], reason=reason)

    return Presence(
        topics.asset_status(asset),
        lambda: status(Availability.ONLINE, None),
        lambda: status(Availability.OFFLINE, "simulator stopped or connection lost"),
    )


class UsvAsset:
    """One simulated USV: each tick it scans the harbour and publishes the scan and its telemetry."""

    def __init__(self, world: HarbourWorld, index: int, bus: ScanPublisher, *, sensor: str, epoch: datetime) -> None:
        self.world = world
        self.index = index
        self.name = world.usv_names[index]
        self.bus = bus
        self.sensor = sensor
        self.epoch = epoch
        self.seq = 0
        self.skipped = 0

    def publish(self, t_s: float) -> Scan:
        """Scan at scene time ``t_s`` and publish it."""
        scan = self.world.scan(self.index, self.world.snapshot(t_s))
        capture = self.epoch + timedelta(seconds=t_s)
        header, points = scan_message(scan, asset=self.name, sensor=self.sensor, seq=self.seq, capture_time=capture)
        self.bus.publish_scan(header, points)
        self.bus.publish(topics.telemetry(self.name), telemetry_message(scan, asset=self.name, capture_time=capture))
        self.seq += 1
        return scan

    def run(self, stop: threading.Event, rate_hz: float) -> None:
        """Publish in real time until ``stop`` is set; ticks that cannot be kept are skipped and counted."""
        period = 1.0 / rate_hz
        start = time.monotonic()
        tick = 0
        while not stop.is_set():
            self.publish(round(tick * period, 3))
            behind = int((time.monotonic() - start) / period) - tick
            if behind > 0:
                self.skipped += behind
                logger.warning("%s: %d scan ticks late, skipped", self.name, behind)
            tick += 1 + max(behind, 0)
            stop.wait(max(0.0, start + tick * period - time.monotonic()))


def main() -> None:
    """Run the configured USVs until SIGINT or SIGTERM."""
    logging.basicConfig(level=logging.INFO)
    bus_settings = settings_or_exit("sim harbour", BusSettings)
    settings = HarbourAssetSettings()
    world = HarbourWorld(HarbourConfig(sea=SeaConfig(state=settings.sea_state)), settings.seed)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    epoch = datetime.now(UTC)
    buses: list[Bus] = []
    threads: list[threading.Thread] = []
    for name in settings.usvs:
        index = world.usv_names.index(name)
        bus = Bus(bus_settings, service=SERVICE, instance=name, presence=asset_presence(name, settings.sensor))
        buses.append(bus.start())
        asset = UsvAsset(world, index, bus, sensor=settings.sensor, epoch=epoch)
        threads.append(threading.Thread(target=asset.run, args=(stop, settings.scan_rate_hz), name=name, daemon=True))
    for thread in threads:
        thread.start()
    stop.wait()
    for thread in threads:
        thread.join(timeout=2.0)
    for bus in buses:
        bus.stop()


if __name__ == "__main__":
    main()
