"""Platforms and gimbals: UAV height and attitude from motion, orbit geometry, pointing and zoom."""

from __future__ import annotations

import math

import numpy as np

from services.sim.world.platforms import MastConfig, MastPlatform, UavFlightConfig, UavPlatform
from services.sim.world.rig import UAV_RGB, CameraRig, Pointing
from services.sim.world.scene import World
from shared.geometry.projection import world_to_pixel


def test_uav_flies_survey_at_its_height_and_banks_into_turns(small_world: World) -> None:
    uav = UavPlatform(
        small_world,
        UavFlightConfig(
            altitude_m=90.0, survey_width_m=300.0, survey_height_m=300.0, leg_spacing_m=75.0, turbulence_deg=0.0
        ),
    )
    states = [uav.state_at(t) for t in np.arange(0.0, uav.motion.period, 1.0)]
    agl = np.array([s.h - s.home_h for s in states])
    assert np.all(np.abs(agl - 90.0) < 0.31)
    rolls = np.array([s.attitude.roll_deg for s in states])
    pitches = np.array([s.attitude.pitch_deg for s in states])
    assert rolls.max() > 5.0 and rolls.min() < -5.0  # lawnmower turns go both ways
    assert np.median(pitches) < -3.0  # nose down in forward flight
    speeds = np.array([math.hypot(*s.velocity_ned[:2]) for s in states])
    assert speeds.max() <= 10.0 + 1e-6


def test_orbit_keeps_its_radius(small_world: World) -> None:
    uav = UavPlatform(small_world, UavFlightConfig(pattern="orbit", orbit_radius_m=120.0, centre_x_m=10.0))
    for t in np.arange(0.0, 90.0, 7.0):
        s = uav.state_at(float(t))
        assert abs(math.hypot(s.x - 10.0, s.y) - 120.0) < 0.1


def test_point_at_puts_the_target_in_the_image_centre(small_world: World) -> None:
    rig = CameraRig(UavPlatform(small_world, UavFlightConfig()), UAV_RGB, Pointing(pitch_deg=-60.0))
    target = small_world.state_at(0.0).actors[0]
    rig.point_at(target.lat, target.lon, target.h)
    for t in (0.0, 12.5, 40.0):
        view = rig.view_at(t)
        px, ok = world_to_pixel(view.pose, view.intrinsics, target.lat, target.lon, target.h)
        assert ok[0]
        assert np.allclose(px[0], [view.intrinsics.cx, view.intrinsics.cy], atol=1e-6)


def test_zoom_narrows_the_field_of_view(small_world: World) -> None:
    rig = CameraRig(MastPlatform(small_world, MastConfig()), UAV_RGB, Pointing(pitch_deg=-10.0))
    wide = rig.view_at(0.0).intrinsics.hfov_deg
    assert rig.set_zoom(4.0) == 4.0
    narrow = rig.view_at(0.0).intrinsics.hfov_deg
    assert narrow < wide / 3.0
    assert rig.set_zoom(1e6) == UAV_RGB.zoom_max


def test_mast_stands_still_and_levelled(small_world: World) -> None:
    mast = MastPlatform(small_world, MastConfig(height_m=15.0))
    a, b = mast.state_at(0.0), mast.state_at(33.0)
    assert (a.lat, a.lon) == (b.lat, b.lon)
    assert abs(a.h - a.home_h - 15.0) < 1e-9
    assert abs(a.attitude.pitch_deg) < 0.1 and abs(a.attitude.roll_deg) < 0.1
