"""The simulated UAV as a real source: its process streams MPEG-TS + KLV and MAVLink over UDP to an ingest
service on a real broker, which alone publishes its frames, telemetry and status; the simulator answers a
zoom command, and the field of view the stream reports narrows."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from bench.support.polling import wait_until
from services.ingest.assets_loader import parse_assets
from services.ingest.config import IngestSettings
from services.ingest.service import IngestService
from shared.bus import Bus, BusSettings, Delivery
from shared.contracts import topics
from shared.contracts.assets import AssetStatus, Availability, StreamState
from shared.contracts.commands import AckStatus, CommandAck, ZoomCommand
from shared.contracts.common import AltitudeReference
from shared.contracts.frames import FrameHeader, PoseQuality
from shared.contracts.telemetry import Telemetry, TelemetrySource
from tests.fixtures.mosquitto import DevBroker
from tests.unit.ingest.test_ingest_ts_source import free_udp_port

pytestmark = [pytest.mark.broker, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[2]


def test_the_streaming_uav_reaches_the_bus_only_through_ingest(mqtt_dev_broker: DevBroker, tmp_path: Path) -> None:
    video, mavlink = free_udp_port(), free_udp_port()
    got: dict[str, list[object]] = {"frames": [], "telemetry": [], "status": [], "acks": []}
    lock = threading.Lock()

    def on(delivery: Delivery) -> None:
        message = delivery.message
        kind = {FrameHeader: "frames", Telemetry: "telemetry", AssetStatus: "status", CommandAck: "acks"}.get(
            type(message)
        )
        if kind is not None:
            with lock:
                got[kind].append(message)

    settings = BusSettings(url=mqtt_dev_broker.url, session_expiry_s=0)
    watcher = Bus(settings, service="streamtest", instance="watch", persistent=False)
    for topic in (
        topics.frames("uav1", "rgb"),
        topics.telemetry("uav1"),
        topics.asset_status("uav1"),
        topics.command_ack("uav1", "rgb"),
    ):
        watcher.subscribe(topic, on)
    watcher.start()
    assert watcher.wait_connected(10)
    loaded = parse_assets(
        f"""
assets:
  - name: uav1
    kind: uav
    commands: asset
    telemetry: {{kind: mavlink_udp, host: 127.0.0.1, port: {mavlink}}}
    cameras:
      - name: rgb
        source: {{kind: mpegts_udp, host: 127.0.0.1, port: {video}}}
        analysis_rate_hz: 2
""",
        tmp_path / "assets.yaml",
    )
    service = IngestService(IngestSettings(instance="stream", whep_port=0, status_interval_s=1.0), settings, loaded)
    env = {
        **os.environ,
        "MQTT_URL": mqtt_dev_broker.url,
        "PYTHONPATH": str(ROOT),
        "INUS_SIM_WORLD_OUTPUT": "stream",
        "INUS_SIM_WORLD_VIDEO_UDP": f"127.0.0.1:{video}",
        "INUS_SIM_WORLD_MAVLINK_UDP": f"127.0.0.1:{mavlink}",
    }
    sim = subprocess.Popen(
        [sys.executable, "-m", "services.sim", "world", "--asset", "uav1"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    service.start()
    try:
        assert wait_until(lambda: len(got["frames"]) >= 3 and got["telemetry"], 90), {k: len(v) for k, v in got.items()}
        frames = [m for m in got["frames"] if isinstance(m, FrameHeader)]
        assert all(f.frame.capture_time.tzinfo is not None for f in frames)
        ref = frames[-1].frame
        assert (ref.width, ref.height, ref.channels) == (1280, 720, 3)
        assert ref.pose is not None and ref.pose_quality is PoseQuality.INTERPOLATED
        assert ref.pose.position.alt_ref is AltitudeReference.MSL and ref.pose.camera is not None
        hfov = ref.pose.camera.hfov_deg
        assert hfov is not None and hfov == pytest.approx(72.0, abs=0.5)
        assert {m.source for m in got["telemetry"] if isinstance(m, Telemetry)} == {TelemetrySource.MAVLINK}
        status = [m for m in got["status"] if isinstance(m, AssetStatus)]
        assert status and status[-1].state is Availability.ONLINE and status[-1].cameras[0].stream is StreamState.OK

        command = ZoomCommand(asset="uav1", camera="rgb", zoom=2.0, issued_by="test")
        watcher.publish(topics.command("uav1", "rgb", command.kind), command)
        assert wait_until(lambda: got["acks"], 20)

        def zoomed() -> bool:
            last = got["frames"][-1]
            assert isinstance(last, FrameHeader) and last.frame.pose is not None and last.frame.pose.camera
            return (last.frame.pose.camera.hfov_deg or 99.0) < hfov - 10

        assert wait_until(zoomed, 20)
        acks = [a for a in got["acks"] if isinstance(a, CommandAck)]
        assert [(a.status, a.handled_by) for a in acks] == [(AckStatus.DONE, "sim-world")]  # one answer, the asset's
    finally:
        service.stop()
        sim.terminate()
        sim.wait(10)
        watcher.stop()
