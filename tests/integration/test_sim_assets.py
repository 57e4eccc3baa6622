"""A simulated asset runs alone, as a process on a real broker: frames, telemetry, status, and commands."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from collections.abc import Callable
from pathlib import Path

import pytest

from bench.support.polling import wait_until
from shared.bus import Bus, BusSettings, Delivery
from shared.contracts import topics
from shared.contracts.assets import AssetStatus, Availability
from shared.contracts.commands import AckStatus, CommandAck, ZoomCommand
from shared.contracts.frames import FrameHeader
from shared.contracts.telemetry import Telemetry
from tests.fixtures.mosquitto import DevBroker

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]


def test_the_thermal_mast_publishes_frames_telemetry_status_and_obeys_zoom(mqtt_dev_broker: DevBroker) -> None:
    got: dict[str, list[Delivery]] = {"frames": [], "telemetry": [], "status": [], "acks": []}
    lock = threading.Lock()

    def keep(kind: str) -> Callable[[Delivery], None]:
        def on(delivery: Delivery) -> None:
            with lock:
                got[kind].append(delivery)

        return on

    settings = BusSettings(url=mqtt_dev_broker.url, session_expiry_s=0)
    watcher = Bus(settings, service="simtest", instance="watch", persistent=False)
    watcher.subscribe(topics.frames("mast1", "thermal"), keep("frames"))
    watcher.subscribe(topics.telemetry("mast1"), keep("telemetry"))
    watcher.subscribe(topics.asset_status("mast1"), keep("status"))
    watcher.subscribe(topics.command_ack("mast1", "thermal"), keep("acks"))
    watcher.start()
    assert watcher.wait_connected(10)
    env = {**os.environ, "MQTT_URL": mqtt_dev_broker.url, "PYTHONPATH": str(ROOT)}
    asset = subprocess.Popen(
        [sys.executable, "-m", "services.sim", "world", "--asset", "mast1"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        assert wait_until(lambda: len(got["frames"]) >= 3 and got["telemetry"] and got["status"], 60)
        header = got["frames"][0].message
        assert isinstance(header, FrameHeader)
        assert (header.frame.width, header.frame.height, header.frame.channels) == (640, 512, 1)
        assert header.frame.pose is not None and header.frame.pose.camera is not None
        assert isinstance(got["telemetry"][0].message, Telemetry)
        status = got["status"][-1].message
        assert isinstance(status, AssetStatus) and status.state is Availability.ONLINE
        wide = header.frame.pose.camera.hfov_deg
        assert wide is not None

        zoom = ZoomCommand(asset="mast1", camera="thermal", issued_by="officer", zoom=2.0)
        watcher.publish(topics.command("mast1", "thermal", "zoom"), zoom)
        assert wait_until(lambda: any(d.message.command_id == zoom.id for d in got["acks"]), 15)  # type: ignore[attr-defined]
        ack = next(d.message for d in got["acks"] if d.message.command_id == zoom.id)  # type: ignore[attr-defined]
        assert isinstance(ack, CommandAck) and ack.status is AckStatus.DONE

        def zoomed() -> bool:
            with lock:
                last = got["frames"][-1].message
            camera = last.frame.pose.camera if isinstance(last, FrameHeader) and last.frame.pose else None
            return camera is not None and camera.hfov_deg is not None and camera.hfov_deg < wide * 0.6

        assert wait_until(zoomed, 15)
    finally:
        asset.terminate()
        asset.wait(15)
    assert wait_until(
        lambda: got["status"][-1].message.state is Availability.OFFLINE,  # type: ignore[attr-defined]
        10,
    )
    watcher.stop()
