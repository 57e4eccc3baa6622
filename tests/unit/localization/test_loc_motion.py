"""Per-track motion state: convergence of speed and heading, the paper's differencing, repeats, eviction."""

from __future__ import annotations

import math

import numpy as np

from services.localization.config import MotionSettings
from services.localization.motion_state import NO_MOTION, Motion, MotionTracker, TrackKey
from shared.geometry.geodesy import LocalOrigin, enu_to_geodetic

ORIGIN = LocalOrigin(38.1, 23.78, 270.0)
KEY: TrackKey = ("uav1", "rgb", "detection", "t1")


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def drive(
    tracker: MotionTracker, key: TrackKey, seconds: float, speed: float, turn_dps: float, noise_m: float, seed: int = 0
) -> list[tuple[float, float, Motion]]:
    """Feed fixes of a vehicle at ``speed`` turning at ``turn_dps`` (10 Hz); returns (true speed, heading, motion)."""
    rng = np.random.default_rng(seed)
    e = n = 0.0
    heading = 30.0
    out = []
    for k in range(int(seconds * 10)):
        t = 1000.0 + k / 10.0
        a = math.radians(heading)
        e, n = e + speed * 0.1 * math.sin(a), n + speed * 0.1 * math.cos(a)
        heading = (heading + turn_dps * 0.1) % 360.0
        noisy = np.array([[e, n, 0.0]]) + np.r_[rng.normal(0.0, noise_m, 2), 0.0]
        lat, lon, h = enu_to_geodetic(noisy, ORIGIN)
        motion = tracker.update(key, t, float(lat[0]), float(lon[0]), float(h[0]), np.eye(2) * noise_m**2)
        out.append((speed, math.degrees(a) % 360.0, motion))
    return out


def test_speed_and_heading_converge_and_are_published_only_then() -> None:
    tracker = MotionTracker(MotionSettings())
    history = drive(tracker, KEY, 20.0, 10.0, 2.0, 0.3)
    first = history[0][2]
    assert first.speed_mps is None and first.heading_deg is None
    late = history[100:]
    assert all(m.speed_mps is not None and m.heading_deg is not None for _, _, m in late)
    speed_err = [(m.speed_mps or 0.0) - s for s, _, m in late]
    heading_err = [((m.heading_deg or 0.0) - h + 180.0) % 360.0 - 180.0 for _, h, m in late]
    assert math.sqrt(np.mean(np.square(speed_err))) < 0.4  # white 0.3 m fixes at 10 Hz
    assert math.sqrt(np.mean(np.square(heading_err))) < 2.5
    differenced = [m for _, _, m in late if m.differenced_speed_mps is not None]
    assert len(differenced) == len(late)
    assert abs(np.mean([m.differenced_speed_mps or 0.0 for m in differenced]) - 10.0) < 0.3


def test_no_heading_at_rest() -> None:
    tracker = MotionTracker(MotionSettings())
    history = drive(tracker, KEY, 10.0, 0.0, 0.0, 0.3)
    last = history[-1][2]
    assert last.heading_deg is None
    assert last.speed_mps is not None and last.speed_mps < 0.5


def test_a_repeated_fix_gets_the_same_answer_and_an_older_one_none() -> None:
    tracker = MotionTracker(MotionSettings())
    cov = np.eye(2)
    tracker.update(KEY, 10.0, 38.1, 23.78, 270.0, cov)
    second = tracker.update(KEY, 10.5, 38.10001, 23.78, 270.0, cov)
    assert tracker.update(KEY, 10.5, 38.10001, 23.78, 270.0, cov) is second
    assert tracker.update(KEY, 10.2, 38.10001, 23.78, 270.0, cov) is NO_MOTION
    assert tracker.counters == {"updates": 2, "repeated": 1, "out_of_order": 1, "evicted": 0}


def test_idle_tracks_are_forgotten_and_the_count_is_bounded() -> None:
    clock = Clock()
    tracker = MotionTracker(MotionSettings(idle_s=30.0, max_tracks=3), clock)
    for i in range(3):
        tracker.update(("a", "c", "detection", f"t{i}"), 1.0, 38.1, 23.78, 270.0, np.eye(2))
    assert len(tracker) == 3
    tracker.update(("a", "c", "detection", "t0"), 2.0, 38.1, 23.78, 270.0, np.eye(2))  # t0 is now the newest
    tracker.update(("a", "c", "detection", "t3"), 1.0, 38.1, 23.78, 270.0, np.eye(2))  # evicts t1, the oldest
    keys = {k[3] for k in tracker._tracks}
    assert keys == {"t0", "t2", "t3"}
    clock.now = 31.0
    tracker.update(("a", "c", "detection", "t9"), 5.0, 38.1, 23.78, 270.0, np.eye(2))
    assert len(tracker) == 1 and tracker.counters["evicted"] == 4
    tracker.forget(("a", "c", "detection", "t9"))
    assert len(tracker) == 0
