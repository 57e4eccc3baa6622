"""Rotation conventions: platform/gimbal Euler angles, MAVLink quaternions vs MISB ST 0601 angles."""

from __future__ import annotations

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from shared.geometry.rotation import (
    Attitude,
    MisbAngles,
    camera_to_ned,
    camera_to_ned_mavlink,
    gimbal_attitude,
    interpolate_rotations,
    lever_arm_ned,
    mavlink_quaternion,
    optical_axis_ned,
)


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (w, x, y, z) quaternions, written out independently of the library."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def _axis_q(axis: int, deg: float) -> np.ndarray:
    q = np.zeros(4)
    q[0] = np.cos(np.radians(deg) / 2)
    q[1 + axis] = np.sin(np.radians(deg) / 2)
    return q


def _q_zyx(yaw: float, pitch: float, roll: float) -> np.ndarray:
    return _qmul(_qmul(_axis_q(2, yaw), _axis_q(1, pitch)), _axis_q(0, roll))


def _mavlink_round_trip(q: np.ndarray, flags: int) -> tuple[np.ndarray, int]:
    """Encode and decode a GIMBAL_DEVICE_ATTITUDE_STATUS, as a gimbal would send it."""
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=154)
    msg = mav.gimbal_device_attitude_status_encode(1, 1, 1000, flags, q.astype(np.float32), 0.0, 0.0, 0.0, 0)
    decoded = mav.parse_char(msg.pack(mav))
    return np.array(decoded.q, dtype=np.float64), decoded.flags


def test_basic_pointing_directions() -> None:
    level = Attitude(0.0, 0.0, 0.0)
    r = camera_to_ned(level, Attitude(0.0, 0.0, 0.0), "platform")
    assert np.allclose(r, [[0, 0, 1], [1, 0, 0], [0, 1, 0]])  # image right = east, image down = down
    down = camera_to_ned(level, Attitude(0.0, -90.0, 0.0), "platform")
    assert np.allclose(optical_axis_ned(down), [0, 0, 1])
    assert np.allclose(down[:, 1], [-1, 0, 0])  # image top towards the heading
    east = camera_to_ned(Attitude(90.0, 0.0, 0.0), Attitude(0.0, -30.0, 0.0), "platform")
    assert np.allclose(optical_axis_ned(east), [0, np.cos(np.radians(30)), np.sin(np.radians(30))])
    rolled = camera_to_ned(Attitude(0.0, 0.0, 20.0), Attitude(0.0, 0.0, 0.0), "platform")
    assert np.allclose(rolled[:, 0], [0, np.cos(np.radians(20)), np.sin(np.radians(20))])  # right wing down


def test_gimbal_frames_differ_as_defined() -> None:
    plat = Attitude(40.0, 8.0, -12.0)
    gim = Attitude(15.0, -35.0, 0.0)
    earth = camera_to_ned(plat, gim, "earth")
    heading = camera_to_ned(plat, gim, "heading")
    assert np.allclose(heading, camera_to_ned(Attitude(0, 0, 0), Attitude(55.0, -35.0, 0.0), "earth"))
    assert np.allclose(earth, camera_to_ned(Attitude(123, 45, 6), gim, "earth"))
    assert not np.allclose(camera_to_ned(plat, gim, "platform"), heading)


@pytest.mark.parametrize("seed", range(6))
def test_mavlink_and_misb_agree_for_same_pointing(seed: int) -> None:
    rng = np.random.default_rng(seed)
    misb = MisbAngles(
        platform_heading_deg=rng.uniform(0, 360),
        platform_pitch_deg=rng.uniform(-15, 15),
        platform_roll_deg=rng.uniform(-25, 25),
        sensor_azimuth_deg=rng.uniform(0, 360),
        sensor_elevation_deg=rng.uniform(-90, 0),
        sensor_roll_deg=rng.uniform(-5, 5),
    )
    r_misb = misb.camera_to_ned()
    # The gimbal's earth-frame quaternion is the platform quaternion times the sensor-relative one.
    q_earth = _qmul(
        _q_zyx(misb.platform_heading_deg, misb.platform_pitch_deg, misb.platform_roll_deg),
        _q_zyx(misb.sensor_azimuth_deg, misb.sensor_elevation_deg, misb.sensor_roll_deg),
    )
    q_vehicle = _qmul(_axis_q(2, -misb.platform_heading_deg), q_earth)  # q_earth = q_delta_yaw * q_vehicle
    earth_flag = mavlink2.GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME
    vehicle_flag = mavlink2.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME
    q_e, flags_e = _mavlink_round_trip(q_earth, earth_flag)
    q_v, flags_v = _mavlink_round_trip(q_vehicle, vehicle_flag)
    r_earth = camera_to_ned_mavlink(misb.platform_heading_deg, q_e, bool(flags_e & earth_flag))
    r_vehicle = camera_to_ned_mavlink(misb.platform_heading_deg, q_v, bool(flags_v & earth_flag))
    assert np.max(np.abs(r_earth - r_misb)) < 1e-6  # float32 on the wire
    assert np.max(np.abs(r_vehicle - r_misb)) < 1e-6
    assert np.allclose(mavlink_quaternion(misb.platform_heading_deg, r_misb, True), q_earth * np.sign(q_earth[0]))


def test_inverses_recover_angles() -> None:
    plat = Attitude(200.0, 5.0, -7.0)
    for frame in ("platform", "heading", "earth"):
        gim = Attitude(-30.0, -50.0, 3.0)
        r = camera_to_ned(plat, gim, frame)
        assert np.allclose(camera_to_ned(plat, gimbal_attitude(plat, r, frame), frame), r)
    misb = MisbAngles.from_camera_to_ned(plat, camera_to_ned(plat, Attitude(10.0, -60.0, 1.0), "platform"))
    assert np.allclose([misb.sensor_azimuth_deg, misb.sensor_elevation_deg, misb.sensor_roll_deg], [10, -60, 1])
    nadir = camera_to_ned(plat, Attitude(0.0, -90.0, 0.0), "earth")
    assert np.allclose(camera_to_ned(plat, gimbal_attitude(plat, nadir, "earth"), "earth"), nadir)


def test_lever_arm_and_interpolation() -> None:
    assert np.allclose(lever_arm_ned(Attitude(90.0, 0.0, 0.0), [1.0, 0.0, 0.5]), [0.0, 1.0, 0.5])
    r0 = Attitude(10.0, -20.0, 0.0).matrix()
    r1 = Attitude(30.0, -20.0, 0.0).matrix()
    mid = interpolate_rotations([0.0, 1.0], np.stack([r0, r1]), 0.5)[0]
    assert np.allclose(Attitude.from_matrix(mid).yaw_deg, 20.0, atol=0.1)
    with pytest.raises(ValueError):
        interpolate_rotations([0.0, 1.0], np.stack([r0, r1]), 1.5)
