"""Speed and heading: one-second differencing (grid convergence) and the constant-velocity Kalman filter."""

from __future__ import annotations

import numpy as np
import pytest

from shared.geometry.geodesy import LocalOrigin, enu_to_geodetic, grid_convergence_deg, utm_zone
from shared.geometry.motion import ConstantVelocityKalman, differenced_motion

RATE_HZ = 10.0


def _vehicle(seed: int, duration_s: float = 60.0, lat0: float = 60.0, lon0: float = 11.9):
    """A manoeuvring vehicle (4-15 m/s, up to 0.5 m/s^2 and 3 deg/s) and its noisy fixes.

    Fix noise: white 0.5 m per axis (centroid and attitude jitter) plus a smooth correlated bias of 1.5 m
    per axis with a 30 s correlation time (GNSS and attitude biases), as the localization fixes have.
    """
    rng = np.random.default_rng(seed)
    n = int(duration_s * RATE_HZ)
    t = np.arange(n) / RATE_HZ
    acc = np.clip(np.cumsum(rng.normal(0, 0.05, n)), -0.5, 0.5)
    turn = np.radians(np.clip(np.cumsum(rng.normal(0, 0.1, n)), -3.0, 3.0))
    speed = np.maximum(rng.uniform(4, 15) + np.cumsum(acc) / RATE_HZ, 3.5)
    heading = np.radians(rng.uniform(0, 360)) + np.cumsum(turn) / RATE_HZ
    east = np.cumsum(speed * np.sin(heading)) / RATE_HZ
    north = np.cumsum(speed * np.cos(heading)) / RATE_HZ
    a = np.exp(-1.0 / (RATE_HZ * 30.0))

    def gauss_markov(drive: np.ndarray) -> np.ndarray:
        out = np.empty_like(drive)
        out[0] = drive[0]
        for k in range(1, len(drive)):
            out[k] = a * out[k - 1] + np.sqrt(1 - a * a) * drive[k]
        return out

    bias = gauss_markov(gauss_markov(rng.normal(0, 1, (n, 2))))
    bias *= 1.5 / bias.std()
    noise = rng.normal(0, 0.5, (n, 2)) + bias
    enu = np.column_stack([east + noise[:, 0], north + noise[:, 1], np.zeros(n)])
    lat, lon, _ = enu_to_geodetic(enu, LocalOrigin(lat0, lon0, 0.0))
    return t, lat, lon, speed, np.degrees(heading) % 360.0


def _angle_error(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    return (np.asarray(a) - np.asarray(b) + 180.0) % 360.0 - 180.0


def test_differencing_is_exact_and_corrects_grid_convergence() -> None:
    t = np.arange(0.0, 10.0, 0.5)
    # True north at 12 m/s at lon 11.9 in zone 32 (central meridian 9): grid convergence about 2.5 deg.
    lat, lon, _ = enu_to_geodetic(np.column_stack([0 * t, 12.0 * t, 0 * t]), LocalOrigin(60.0, 11.9, 0.0))
    motion = differenced_motion(t, lat, lon)
    assert motion.zone == utm_zone(60.0, 11.9) and len(motion.speed_mps) == len(t) - 2
    assert np.allclose(motion.t_end - motion.t_start, 1.0)
    assert np.allclose(motion.speed_mps, 12.0, atol=0.01)
    gamma = grid_convergence_deg(60.0, 11.9)[0]
    assert gamma > 2.0
    assert np.allclose(_angle_error(motion.grid_azimuth_deg, -gamma), 0.0, atol=0.05)
    assert np.allclose(_angle_error(motion.heading_deg, 0.0), 0.0, atol=0.01)


def test_differencing_across_a_zone_edge_stays_metric() -> None:
    t = np.arange(0.0, 20.0, 1.0)
    lat, lon, _ = enu_to_geodetic(np.column_stack([10.0 * t, 0 * t, 0 * t]), LocalOrigin(48.0, 11.9988, 0.0))
    assert lon[0] < 12.0 < lon[-1]
    motion = differenced_motion(t, lat, lon)
    assert np.allclose(motion.speed_mps, 10.0, rtol=1e-3)  # UTM scale factor at the edge only
    assert np.allclose(_angle_error(motion.heading_deg, 90.0), 0.0, atol=0.01)


def test_kalman_speed_and_heading_accuracy() -> None:
    speed_err, heading_err, speed_sigma = [], [], []
    for seed in range(6):
        t, lat, lon, speed, heading = _vehicle(seed)
        kf = ConstantVelocityKalman()
        for k in range(len(t)):
            est = kf.update(float(t[k]), float(lat[k]), float(lon[k]), np.eye(2) * (0.5**2 + 1.5**2))
            if t[k] > 5.0:
                speed_err.append(est.speed_mps - speed[k])
                heading_err.append(float(_angle_error(est.heading_deg, heading[k])))
                speed_sigma.append(est.speed_sigma_mps)
    speed_rms = float(np.sqrt(np.mean(np.square(speed_err))))
    heading_rms = float(np.sqrt(np.mean(np.square(heading_err))))
    assert speed_rms <= 0.5, speed_rms
    assert heading_rms <= 5.0, heading_rms
    assert 1.0 <= np.mean(speed_sigma) / speed_rms <= 4.0  # not over-confident, not absurdly pessimistic


def test_kalman_refuses_time_going_backwards_and_reports_unknown_heading_at_rest() -> None:
    kf = ConstantVelocityKalman()
    first = kf.update(0.0, 60.0, 10.0, np.eye(2))
    assert first.heading_sigma_deg == 180.0
    kf.update(1.0, 60.0, 10.0, np.eye(2))
    with pytest.raises(ValueError):
        kf.update(0.5, 60.0, 10.0, np.eye(2))
