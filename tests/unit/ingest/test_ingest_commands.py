"""Zoom and point commands: carried out, forwarded as real MAVLink datagrams, and acknowledged."""

from __future__ import annotations

import logging
import math
import socket
from collections.abc import Iterator
from datetime import timedelta

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from services.ingest.alignment import PoseBuffer
from services.ingest.assets import AssetConfig
from services.ingest.commands import CameraTarget, CommandHandler
from services.ingest.mavlink_out import AutopilotLink
from services.ingest.pipeline import CameraPipeline
from services.ingest.sources import PushedFrames
from shared.bus import Delivery
from shared.contracts import topics
from shared.contracts.commands import AckStatus, CommandAck, GeoTarget, PixelTarget, PointCommand, ZoomCommand
from shared.contracts.topics import CommandKind
from shared.geometry.camera import Intrinsics
from tests.unit.ingest.ingest_media import LAT0, LON0, T0, flight


@pytest.fixture
def autopilot_socket() -> Iterator[socket.socket]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(2.0)
    yield sock
    sock.close()


def make_target(port: int, *, mode: str = "pitchyaw", zoom_mode: str = "digital", poses: bool = True) -> CameraTarget:
    cfg = AssetConfig.model_validate(
        {
            "name": "uav1",
            "kind": "uav",
            "autopilot": {"host": "127.0.0.1", "port": port, "system_id": 7, "component_id": 1},
            "ground": {"height_m": 200.0, "geoid_undulation_m": 35.0},
            "cameras": [
                {"name": "rgb", "source": {"kind": "sim"}, "gimbal": {"mode": mode}, "zoom": {"mode": zoom_mode}},
                {"name": "fixed", "source": {"kind": "sim"}},
            ],
        }
    )
    camera = cfg.cameras[0]
    pipeline = CameraPipeline(
        "uav1",
        camera,
        PushedFrames("x", timeout_s=1),
        publisher=None,
        live=None,
        intrinsics=lambda w, h: Intrinsics.from_hfov(w, h, 60.0),
    )
    pipeline.size = (640, 480)
    pipeline.last_capture = T0 + timedelta(seconds=1.0)
    buffer = PoseBuffer()
    if poses:
        buffer.extend(flight("uav1", 2.0))
    return CameraTarget(cfg, camera, pipeline, buffer, AutopilotLink(cfg.autopilot))  # type: ignore[arg-type]


def deliver(command: ZoomCommand | PointCommand) -> Delivery:
    topic = topics.command(command.asset, command.camera, command.kind)
    return Delivery(topic, topics.parse(topic), command, None, False, 0.0)


def handle(target: CameraTarget, command: ZoomCommand | PointCommand) -> list[CommandAck]:
    acks: list[CommandAck] = []
    CommandHandler("ingest", {("uav1", target.camera.name): target}, acks.append).handle(deliver(command))
    return acks


def decode(sock: socket.socket) -> mavlink2.MAVLink_message:
    data, _ = sock.recvfrom(2048)
    return mavlink2.MAVLink(None).decode(bytearray(data))


def test_digital_zoom_is_done_and_beyond_max_rejected(autopilot_socket: socket.socket) -> None:
    target = make_target(autopilot_socket.getsockname()[1])
    (ack,) = handle(target, ZoomCommand(asset="uav1", camera="rgb", issued_by="op", zoom=3.0))
    assert ack.status is AckStatus.DONE and ack.kind is CommandKind.ZOOM and ack.handled_by == "ingest"
    assert target.pipeline.digital_zoom == 3.0
    (ack,) = handle(target, ZoomCommand(asset="uav1", camera="rgb", issued_by="op", zoom=20.0))
    assert ack.status is AckStatus.REJECTED and "beyond" in (ack.reason or "")
    assert target.pipeline.digital_zoom == 3.0


def test_optical_zoom_goes_to_the_camera_over_mavlink(autopilot_socket: socket.socket) -> None:
    target = make_target(autopilot_socket.getsockname()[1], zoom_mode="mavlink")
    (ack,) = handle(target, ZoomCommand(asset="uav1", camera="rgb", issued_by="op", zoom=4.5))
    assert ack.status is AckStatus.ACCEPTED and target.pipeline.digital_zoom == 1.0
    msg = decode(autopilot_socket)
    assert msg.get_type() == "COMMAND_LONG" and msg.command == mavlink2.MAV_CMD_SET_CAMERA_ZOOM
    assert msg.target_system == 7 and msg.target_component == 100
    assert msg.param1 == mavlink2.ZOOM_TYPE_RANGE and msg.param2 == pytest.approx(50.0)


def test_point_at_location_sends_pitch_yaw_from_the_pose(autopilot_socket: socket.socket) -> None:
    target = make_target(autopilot_socket.getsockname()[1])
    # the UAV at t=1 s: 10 m north of LAT0, 371 m MSL (406 m ellipsoid), i.e. 206 m above the 200 m ground
    lat = LAT0 + 10.0 / 111_000.0 + 206.0 / 111_000.0
    (ack,) = handle(
        target, PointCommand(asset="uav1", camera="rgb", issued_by="op", location=GeoTarget(lat=lat, lon=LON0))
    )
    assert ack.status is AckStatus.ACCEPTED, ack.reason
    msg = decode(autopilot_socket)
    assert msg.get_type() == "GIMBAL_MANAGER_SET_PITCHYAW" and msg.target_system == 7
    assert msg.flags & mavlink2.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME
    assert math.degrees(msg.pitch) == pytest.approx(-45.0, abs=0.3)
    assert math.degrees(msg.yaw) == pytest.approx(0.0, abs=0.3)


def test_point_roi_mode_sends_do_set_roi_location_msl(autopilot_socket: socket.socket) -> None:
    target = make_target(autopilot_socket.getsockname()[1], mode="roi")
    (ack,) = handle(
        target,
        PointCommand(
            asset="uav1",
            camera="rgb",
            issued_by="op",
            location=GeoTarget(lat=LAT0 + 0.002, lon=LON0 + 0.001, alt_m=210.0),
        ),
    )
    assert ack.status is AckStatus.ACCEPTED
    msg = decode(autopilot_socket)
    assert msg.get_type() == "COMMAND_INT" and msg.command == mavlink2.MAV_CMD_DO_SET_ROI_LOCATION
    assert msg.frame == mavlink2.MAV_FRAME_GLOBAL and msg.z == pytest.approx(175.0)
    assert msg.x == round((LAT0 + 0.002) * 1e7)


def test_point_through_a_pixel_and_rejections(autopilot_socket: socket.socket) -> None:
    port = autopilot_socket.getsockname()[1]
    target = make_target(port)
    (ack,) = handle(target, PointCommand(asset="uav1", camera="rgb", issued_by="op", pixel=PixelTarget(u=319.5, v=0)))
    assert ack.status is AckStatus.ACCEPTED
    msg = decode(autopilot_socket)
    assert math.degrees(msg.pitch) == pytest.approx(-45.0 + 23.4, abs=0.3)  # top edge: half the vertical FOV up
    (ack,) = handle(
        target,
        PointCommand(
            asset="uav1", camera="rgb", issued_by="op", location=GeoTarget(lat=LAT0 + 0.01, lon=LON0, alt_m=5000.0)
        ),
    )
    assert ack.status is AckStatus.REJECTED and "outside the gimbal's range" in (ack.reason or "")
    blind = make_target(port, poses=False)
    (ack,) = handle(blind, PointCommand(asset="uav1", camera="rgb", issued_by="op", location=GeoTarget(lat=1, lon=2)))
    assert ack.status is AckStatus.REJECTED and "telemetry missing" in (ack.reason or "")
    fixed = make_target(port)
    fixed.camera = fixed.asset.cameras[1]
    (ack,) = handle(fixed, PointCommand(asset="uav1", camera="fixed", issued_by="op", location=GeoTarget(lat=1, lon=2)))
    assert ack.status is AckStatus.REJECTED and "no controllable gimbal" in (ack.reason or "")


def test_commands_for_other_cameras_are_left_to_their_owner(autopilot_socket: socket.socket) -> None:
    target = make_target(autopilot_socket.getsockname()[1])
    acks: list[CommandAck] = []
    handler = CommandHandler("ingest", {("uav1", "rgb"): target}, acks.append)
    handler.handle(deliver(ZoomCommand(asset="sim_uav", camera="rgb", issued_by="op", zoom=2.0)))
    assert acks == [] and handler.by_issuer == {}


def test_each_command_carried_out_is_counted_and_logged_with_its_issuer(
    autopilot_socket: socket.socket, caplog: pytest.LogCaptureFixture
) -> None:
    target = make_target(autopilot_socket.getsockname()[1])
    acks: list[CommandAck] = []
    handler = CommandHandler("ingest", {("uav1", "rgb"): target}, acks.append)
    forged = ZoomCommand(asset="uav1", camera="rgb", issued_by="mallory", zoom=2.0)
    with caplog.at_level(logging.INFO, logger="services.ingest.commands"):
        for command in (ZoomCommand(asset="uav1", camera="rgb", issued_by="op", zoom=3.0), forged):
            handler.handle(deliver(command))
    assert handler.by_issuer == {"op": 1, "mallory": 1} and len(acks) == 2
    assert any(forged.id in r.getMessage() and "'mallory'" in r.getMessage() for r in caplog.records)
