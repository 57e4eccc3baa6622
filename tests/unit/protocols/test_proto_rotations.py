"""Gimbal angle frames: quaternions agree with scipy and with the platform's geometry module."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from shared.contracts.common import AngleFrame, Attitude, GimbalAttitude
from shared.geometry import rotation as geometry
from shared.protocols.rotations import (
    gimbal_in_earth,
    gimbal_in_platform,
    level_pitch,
    quat_from_ypr,
    wrap_deg,
    ypr_from_quat,
)

yaw = st.floats(-179, 179)
pitch = st.floats(-85, 85)
roll = st.floats(-60, 60)


@settings(max_examples=50, deadline=None)
@given(y=yaw, p=pitch, r=roll)
def test_quaternion_matches_scipy_zyx_and_inverts(y: float, p: float, r: float) -> None:
    w, x, qy, z = quat_from_ypr(y, p, r)
    expected = Rotation.from_euler("ZYX", [y, p, r], degrees=True).as_matrix()
    assert np.allclose(Rotation.from_quat([x, qy, z, w]).as_matrix(), expected, atol=1e-9)
    assert ypr_from_quat((w, x, qy, z)) == pytest.approx((y, p, r), abs=1e-6)


@settings(max_examples=50, deadline=None)
@given(py=yaw, pp=st.floats(-30, 30), pr=st.floats(-30, 30), gy=yaw, gp=st.floats(-80, 10), gr=st.floats(-5, 5))
def test_frame_changes_agree_with_the_geometry_module(
    py: float, pp: float, pr: float, gy: float, gp: float, gr: float
) -> None:
    platform = Attitude(yaw_deg=py, pitch_deg=pp, roll_deg=pr)
    relative = GimbalAttitude(yaw_deg=gy, pitch_deg=gp, roll_deg=gr, frame=AngleFrame.PLATFORM)
    earth = gimbal_in_earth(platform, relative)
    assert earth.frame is AngleFrame.EARTH
    geo_platform = geometry.Attitude(py, pp, pr)
    via_platform = geometry.camera_to_ned(geo_platform, geometry.Attitude(gy, gp, gr), "platform")
    via_earth = geometry.camera_to_ned(
        geo_platform, geometry.Attitude(earth.yaw_deg, earth.pitch_deg, earth.roll_deg), "earth"
    )
    assert np.allclose(via_platform, via_earth, atol=1e-9)
    back = gimbal_in_platform(platform, earth)
    assert back.frame is AngleFrame.PLATFORM
    assert (wrap_deg(back.yaw_deg - gy), back.pitch_deg, back.roll_deg) == pytest.approx((0.0, gp, gr), abs=1e-6)


def test_frames_already_right_are_returned_as_they_are() -> None:
    platform = Attitude(yaw_deg=10, pitch_deg=0, roll_deg=0)
    earth = GimbalAttitude(yaw_deg=1, pitch_deg=-2, roll_deg=0, frame=AngleFrame.EARTH)
    assert gimbal_in_earth(platform, earth) is earth


@pytest.mark.parametrize(("angles", "folded"), [((0, 120, 0), (180, 60, 180)), ((10, -100, 5), (-170, -80, -175))])
def test_level_pitch_keeps_the_orientation(
    angles: tuple[float, float, float], folded: tuple[float, float, float]
) -> None:
    assert level_pitch(*angles) == pytest.approx(folded)
    a = Rotation.from_euler("ZYX", angles, degrees=True).as_matrix()
    b = Rotation.from_euler("ZYX", folded, degrees=True).as_matrix()
    assert np.allclose(a, b, atol=1e-9)


def test_zero_quaternion_is_refused() -> None:
    with pytest.raises(ValueError, match="not a rotation"):
        ypr_from_quat((0.0, 0.0, 0.0, 0.0))
