"""The ingest service against a real Mosquitto: frames with interpolated pose, status, commands, retries."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable, Iterator
from datetime import UTC, datetime
from pathlib import Path

import cv2
import numpy as np
import pytest

from bench.support.polling import wait_until
from services.ingest.assets_loader import parse_assets
from services.ingest.config import IngestSettings
from services.ingest.service import IngestService
from services.stack.servers import free_port
from shared.bus import Bus, BusSettings, Delivery
from shared.contracts import topics
from shared.contracts.assets import AssetStatus, Availability, StreamState
from shared.contracts.commands import AckStatus, CommandAck, GeoTarget, PointCommand, ZoomCommand
from shared.contracts.frames import FrameHeader, FrameRef, PoseQuality
from shared.contracts.telemetry import Telemetry
from shared.protocols.mavlink_encode import MavlinkEncoder
from tests.fixtures.mosquitto import DevBroker
from tests.unit.ingest.ingest_media import T0, flight, hfov, write_images, write_tlog, write_video, yaw_error

pytestmark = pytest.mark.broker


class Watcher:
    """A plain consumer on the broker recording what ingest publishes."""

    def __init__(self, url: str) -> None:
        self.bus = Bus(BusSettings(url=url), service="probe", instance=f"p{time.monotonic_ns()}", persistent=False)
        self.frames: list[tuple[FrameHeader, bytes]] = []
        self.status: list[AssetStatus] = []
        self.acks: list[CommandAck] = []
        self.telemetry: list[Telemetry] = []
        self.lock = threading.Lock()

    def on(self, delivery: Delivery) -> None:
        message = delivery.message
        with self.lock:
            if isinstance(message, FrameHeader) and isinstance(delivery.data, bytes):
                self.frames.append((message, delivery.data))
            elif isinstance(message, AssetStatus):
                self.status.append(message)
            elif isinstance(message, CommandAck):
                self.acks.append(message)
            elif isinstance(message, Telemetry):
                self.telemetry.append(message)

    def watch(self, asset: str, camera: str) -> Watcher:
        for topic in (
            topics.frames(asset, camera),
            topics.asset_status(asset),
            topics.command_ack(asset, camera),
            topics.telemetry(asset),
        ):
            self.bus.subscribe(topic, self.on)
        self.bus.start()
        assert self.bus.wait_connected(5)
        return self

    def latest_status(self) -> AssetStatus | None:
        with self.lock:
            return self.status[-1] if self.status else None


@pytest.fixture
def start_service(mqtt_dev_broker: DevBroker) -> Iterator[Callable[[str, Path], IngestService]]:
    running: list[IngestService] = []

    def start(text: str, folder: Path) -> IngestService:
        loaded = parse_assets(text, folder / "assets.yaml")
        settings = IngestSettings(instance=f"t{len(running)}", whep_port=0, status_interval_s=1.0)
        service = IngestService(settings, BusSettings(url=mqtt_dev_broker.url), loaded).start()
        running.append(service)
        assert service.wait_connected(5)
        return service

    yield start
    for service in running:
        service.stop()


def test_video_with_tlog_frames_status_and_commands(
    mqtt_dev_broker: DevBroker, start_service: Callable[[str, Path], IngestService], tmp_path: Path
) -> None:
    write_video(tmp_path / "clip.mp4", 36, fps=12.0)
    write_tlog(tmp_path / "flight.tlog", flight("uav7", 3.0, rate_hz=3.0, yaw0=176.0, yaw_rate=20.0))
    truth = flight("uav7", 3.0, rate_hz=100.0, yaw0=176.0, yaw_rate=20.0)
    watcher = Watcher(mqtt_dev_broker.url).watch("uav7", "rgb")
    service = start_service(
        f"""
assets:
  - name: uav7
    kind: uav
    telemetry: {{kind: tlog, path: flight.tlog}}
    cameras:
      - name: rgb
        source: {{kind: file, path: clip.mp4, loop: true, start_time: "{T0.isoformat()}"}}
        analysis_rate_hz: 4
        jpeg_quality: 80
""",
        tmp_path,
    )
    try:
        assert wait_until(lambda: len(watcher.frames) >= 6)
        headers = [h for h, _ in watcher.frames[:6]]
        assert [h.frame.seq for h in headers] == list(range(6))
        times = [(h.frame.capture_time - T0).total_seconds() for h in headers]
        assert np.allclose(np.diff(times), 0.25, atol=0.01)
        for header in headers:
            ref = header.frame
            assert ref.pose_quality is PoseQuality.INTERPOLATED and ref.pose is not None
            k = round((ref.capture_time - T0).total_seconds() * 100)
            assert yaw_error(ref.pose.platform.yaw_deg, truth[k].platform.yaw_deg) < 0.2  # type: ignore[union-attr]
            assert abs(ref.pose.position.lat - truth[k].position.lat) < 1e-7
            assert ref.pose.camera is not None and abs(ref.pose.camera.hfov_deg - 60.0) < 1e-3  # type: ignore[operator]
        assert any(0 < h.frame.pose_age_s < 0.2 for h in headers)  # type: ignore[operator]
        image = cv2.imdecode(np.frombuffer(watcher.frames[0][1], np.uint8), cv2.IMREAD_COLOR)
        assert image is not None and image.shape == (240, 320, 3)

        assert wait_until(lambda: (s := watcher.latest_status()) is not None and s.cameras[0].stream is StreamState.OK)
        status = watcher.latest_status()
        assert status is not None and status.state is Availability.ONLINE and status.kind.value == "uav"
        assert status.cameras[0].whep_url == service.whep.url_for("uav7", "rgb")
        assert wait_until(lambda: len(watcher.telemetry) >= 3)  # the tlog replayed onto the bus

        zoom = ZoomCommand(asset="uav7", camera="rgb", issued_by="officer", zoom=2.0)
        watcher.bus.publish(topics.command("uav7", "rgb", "zoom"), zoom)
        point = PointCommand(asset="uav7", camera="rgb", issued_by="officer", location=GeoTarget(lat=38.1, lon=23.78))
        watcher.bus.publish(topics.command("uav7", "rgb", "point"), point)
        assert wait_until(lambda: len(watcher.acks) >= 2)
        acks = {a.command_id: a for a in watcher.acks}
        assert acks[zoom.id].status is AckStatus.DONE
        assert acks[point.id].status is AckStatus.REJECTED and "no controllable gimbal" in (acks[point.id].reason or "")
        count = len(watcher.frames)
        assert wait_until(lambda: len(watcher.frames) >= count + 3)
        zoomed = watcher.frames[-1][0].frame
        assert zoomed.pose is not None and zoomed.pose.camera is not None and zoomed.pose.camera.zoom == 2.0
        assert abs(zoomed.pose.camera.hfov_deg - hfov(2.0, 60.0)) < 1e-3  # type: ignore[operator]
    finally:
        service.stop()
    assert wait_until(lambda: (s := watcher.latest_status()) is not None and s.state is Availability.OFFLINE)
    watcher.bus.stop()


def test_image_folder_fixed_pose_and_a_missing_source_retried(
    mqtt_dev_broker: DevBroker, start_service: Callable[[str, Path], IngestService], tmp_path: Path
) -> None:
    write_images(tmp_path / "seq", 6)
    watcher = Watcher(mqtt_dev_broker.url).watch("mast3", "thermal")
    service = start_service(
        f"""
assets:
  - name: mast3
    kind: fixed_camera
    telemetry:
      kind: fixed
      position: {{lat: 38.1, lon: 23.78, alt_m: 282.0}}
      gimbal: {{pitch_deg: -10}}
    cameras:
      - name: thermal
        modality: thermal
        source: {{kind: images, folder: seq, fps: 10, start_time: "{T0.isoformat()}"}}
        analysis_rate_hz: 10
        hfov_deg: 32
      - name: late
        source: {{kind: file, path: late.mp4, loop: true}}
        retry_min_s: 0.2
        retry_max_s: 0.4
""",
        tmp_path,
    )
    try:
        assert wait_until(lambda: len(watcher.frames) >= 6)
        refs = [h.frame for h, _ in watcher.frames[:6]]
        assert [round((r.capture_time - T0).total_seconds(), 2) for r in refs] == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
        assert all(r.pose_quality is PoseQuality.FIXED and r.channels == 1 for r in refs)
        assert refs[0].pose is not None and refs[0].pose.gimbal is not None and refs[0].pose.gimbal.pitch_deg == -10
        image = cv2.imdecode(np.frombuffer(watcher.frames[3][1], np.uint8), cv2.IMREAD_UNCHANGED)
        assert (
            image is not None and image.ndim == 2 and int(np.argmax(image[10] > 200)) == 30
        )  # frame 3 of the sorted sequence

        def late_state() -> StreamState | None:
            status = service.status("mast3")
            return next(c.stream for c in status.cameras if c.camera == "late")

        assert wait_until(lambda: late_state() is StreamState.RETRYING)
        assert wait_until(
            lambda: any(
                c.camera == "late" and c.stream is StreamState.RETRYING and "no such file" in (c.detail or "")
                for s in list(watcher.status)
                for c in s.cameras
            )
        )
        thermal = next(c for c in service.status("mast3").cameras if c.camera == "thermal")
        assert thermal.stream is StreamState.FAILED and "last image" in (thermal.detail or "")
        write_video(tmp_path / "tmp.mp4", 10).rename(tmp_path / "late.mp4")
        assert wait_until(lambda: late_state() is StreamState.OK)
        assert wait_until(lambda: any(t.source.value == "fixed" for t in watcher.telemetry), timeout=3)
    finally:
        watcher.bus.stop()
        service.stop()


def test_live_mavlink_pose_and_simulator_frames_relayed(
    mqtt_dev_broker: DevBroker, start_service: Callable[[str, Path], IngestService], tmp_path: Path
) -> None:
    write_images(tmp_path / "seq", 10)
    port = free_port()
    watcher = Watcher(mqtt_dev_broker.url).watch("uav8", "rgb")
    service = start_service(
        f"""
assets:
  - name: uav8
    kind: uav
    telemetry: {{kind: mavlink_udp, host: 127.0.0.1, port: {port}}}
    cameras:
      - name: rgb
        source: {{kind: images, folder: seq, fps: 10, loop: true}}
        analysis_rate_hz: 5
  - name: simx
    kind: uav
    cameras:
      - name: rgb
        source: {{kind: sim}}
""",
        tmp_path,
    )
    stop = threading.Event()

    def vehicle() -> None:
        encoder, sock = MavlinkEncoder(system_id=1), socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        boot0 = time.monotonic()
        while not stop.is_set():
            (sample,) = flight("uav8", 0.0, start=datetime.now(UTC))
            for frame in encoder.telemetry_frames(sample, int((time.monotonic() - boot0) * 1000)):
                sock.sendto(frame, ("127.0.0.1", port))
            time.sleep(0.1)
        sock.close()

    simulator = Bus(BusSettings(url=mqtt_dev_broker.url), service="sim", instance="t", persistent=False)
    simulator.start()
    sender = threading.Thread(target=vehicle, daemon=True)
    try:
        sender.start()
        assert simulator.wait_connected(5)
        ok, jpeg = cv2.imencode(".jpg", np.zeros((48, 64, 3), np.uint8))
        assert ok
        for k in range(15):
            ref = FrameRef(asset="simx", camera="rgb", seq=k, capture_time=datetime.now(UTC), width=64, height=48)
            simulator.publish_frame(FrameHeader(frame=ref), jpeg.tobytes())
            time.sleep(0.05)
        assert wait_until(lambda: len(watcher.frames) >= 8)
        refs = [h.frame for h, _ in watcher.frames[3:8]]
        assert all(r.pose_quality is PoseQuality.INTERPOLATED for r in refs), [r.pose_quality for r in refs]
        assert all(r.pose is not None and abs(r.pose.position.lat - 38.103) < 1e-6 for r in refs)
        assert wait_until(lambda: any(t.source.value == "mavlink" for t in watcher.telemetry))
        sim = service.assets["simx"].pipelines[0]
        assert sim.status().state is StreamState.OK and sim.status().frames >= 10
        assert sim.publisher is None and service.assets["simx"].bus is None  # the simulator owns the asset
        assert ("simx", "rgb") in service.encoders and ("simx", "rgb") not in service.commands.targets
    finally:
        stop.set()
        sender.join(2)
        simulator.stop()
        watcher.bus.stop()
