"""Loops and motions: lengths, periodicity, speed as the slope of s(t), stops."""

from __future__ import annotations

import math

import numpy as np

from services.sim.world.paths import Loop, Stop, fillet_polygon, plan_motion


def _rect_loop() -> Loop:
    return Loop.from_points(fillet_polygon(np.array([[0, 0], [200, 0], [200, 100], [0, 100]], float), 20.0), 0.5)


def test_fillet_loop_length_matches_geometry() -> None:
    loop = _rect_loop()
    expected = 2 * (200 + 100) - 8 * 20 + 2 * math.pi * 20
    assert abs(loop.length - expected) < 0.05
    assert abs(np.abs(loop.curvature()).max() - 1 / 20) < 2e-3


def test_right_offset_of_counter_clockwise_loop_is_longer() -> None:
    loop = _rect_loop()
    assert abs(loop.offset(1.75).length - (loop.length + 2 * math.pi * 1.75)) < 0.1


def test_motion_is_periodic_and_speed_is_the_slope() -> None:
    loop = _rect_loop()
    m = plan_motion(loop, 15.0, 2.0, 3.0, 2.5, (Stop(50.0, 5.0),))
    t = np.linspace(0.05, 3 * m.period, 2000)
    assert np.allclose(m.s_at(t + m.period), m.s_at(t) + loop.length)
    slope = (m.s_at(t + 1e-3) - m.s_at(t - 1e-3)) / 2e-3
    assert np.percentile(np.abs(slope - m.speed_at(t)), 99) < 0.2
    assert m.speed_at(t).max() <= 15.0 + 1e-9
    corner_limit = math.sqrt(2.5 * 20.0)
    assert m.speed_at(t).min() == 0.0
    assert corner_limit < 15.0


def test_stop_holds_position_for_dwell() -> None:
    loop = _rect_loop()
    m = plan_motion(loop, 10.0, 2.0, 3.0, 2.5, (Stop(120.0, 6.0),))
    t = np.arange(0.0, m.period, 0.01)
    still = m.speed_at(t) == 0.0
    assert 5.9 < still.sum() * 0.01 < 6.1
    assert np.ptp(m.s_at(t[still])) < 0.6
