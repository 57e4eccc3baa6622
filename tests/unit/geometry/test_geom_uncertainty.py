"""Fix uncertainty: CE90 of non-circular Gaussians, ellipse, and Monte-Carlo calibration of CE90/LE90."""

from __future__ import annotations

import numpy as np
import pytest

from shared.geometry.camera import Distortion, Intrinsics
from shared.geometry.geodesy import LocalOrigin, geodetic_to_enu, ned_to_ecef_matrix, ned_to_geodetic
from shared.geometry.projection import CameraPose, world_to_pixel
from shared.geometry.rotation import Attitude, small_rotation
from shared.geometry.surface import EllipsoidHeight, HeightGrid
from shared.geometry.uncertainty import ErrorModel, ce90_from_cov2, error_ellipse, localize

INTR = Intrinsics.from_hfov(1920, 1080, 62.0, Distortion(k1=-0.2, k2=0.05, p1=0.0005))


def test_ce90_limits_and_non_circular_case() -> None:
    assert np.isclose(ce90_from_cov2(np.eye(2))[0], np.sqrt(-2 * np.log(0.1)), atol=1e-6)
    assert np.isclose(ce90_from_cov2(np.diag([4.0, 0.0]))[0], 2 * 1.6448536, atol=1e-6)
    cov = np.array([[4.0, 1.3], [1.3, 0.7]])
    ce = ce90_from_cov2(cov)[0]
    samples = np.random.default_rng(0).multivariate_normal([0, 0], cov, 400_000)
    assert abs(np.mean(np.hypot(samples[:, 0], samples[:, 1]) <= ce) - 0.9) < 0.002
    naive = 2.146 * np.sqrt(np.trace(cov) / 2)
    assert abs(naive - ce) > 0.05 * ce  # the circular formula would be wrong here


def test_error_ellipse_orientation() -> None:
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    axis = np.array([s, c])  # (east, north) of azimuth 30 deg
    cov = 9.0 * np.outer(axis, axis) + 1.0 * np.outer([c, -s], [c, -s])
    major, minor, az = error_ellipse(cov)
    assert np.isclose(az[0], 30.0) and np.isclose(major[0], 2.1460 * 3, atol=1e-3)
    assert np.isclose(minor[0], 2.1460, atol=1e-3)


def _monte_carlo(model: ErrorModel, look_down: float, n: int, seed: int):
    """True targets seen from a true pose; the system sees noisy pose, time, pixel and terrain height."""
    rng = np.random.default_rng(seed)
    h_ground = 50.0
    truth = CameraPose.from_platform(
        59.9, 10.7, h_ground + 100.0, Attitude(30.0, 3.0, -4.0), Attitude(10.0, -look_down, 0.0), "heading"
    )
    origin = LocalOrigin(truth.lat, truth.lon, truth.h_ellipsoid)
    axis = truth.R_cam_to_ned[:, 2]
    centre = (100.0 / axis[2]) * axis  # optical axis hits the ground here (NED from the camera)
    offsets = rng.uniform(-15, 15, (n, 2))
    tgt_ned = np.column_stack([centre[0] + offsets[:, 0], centre[1] + offsets[:, 1], np.full(n, 100.0)])
    lat_t, lon_t, _ = ned_to_geodetic(tgt_ned, origin)
    h_t = h_ground + rng.normal(0, model.sigma_surface_m, n)  # terrain differs from the assumed height
    px_true, valid = world_to_pixel(truth, INTR, lat_t, lon_t, h_t)
    assert valid.all()
    vel = np.array(model.velocity_ned_mps)
    poses = []
    for _ in range(n):
        dt = rng.normal(0, model.sigma_time_s) if model.sigma_time_s else 0.0
        d_ned = rng.normal(0, [model.sigma_horizontal_m, model.sigma_horizontal_m, model.sigma_vertical_m])
        la, lo, hh = ned_to_geodetic((d_ned + vel * dt)[None], origin)
        tilt, head = np.radians(model.sigma_tilt_deg), np.radians(model.sigma_heading_deg)
        rot = small_rotation(rng.normal(0, [tilt, tilt, head]))
        r = ned_to_ecef_matrix(la[0], lo[0]).T @ ned_to_ecef_matrix(truth.lat, truth.lon) @ rot @ truth.R_cam_to_ned
        poses.append(CameraPose(float(la[0]), float(lo[0]), float(hh[0]), r))
    px = px_true + rng.normal(0, model.sigma_pixel, (n, 2))
    fix, unc = localize(poses, INTR, px, EllipsoidHeight(h_ground), model)
    assert fix.valid.all() and unc.defined.all()
    est = geodetic_to_enu(fix.lat, fix.lon, fix.h, origin)
    true = geodetic_to_enu(lat_t, lon_t, h_t, origin)
    horizontal = np.hypot(est[:, 0] - true[:, 0], est[:, 1] - true[:, 1])
    vertical = np.abs(est[:, 2] - true[:, 2])
    return horizontal, vertical, unc


def test_issue_case_is_calibrated_and_median_within_3m() -> None:
    model = ErrorModel(
        sigma_horizontal_m=1.0,
        sigma_vertical_m=1.5,
        sigma_tilt_deg=0.5,
        sigma_heading_deg=0.5,
        sigma_pixel=1.0,
        sigma_time_s=0.02,
        sigma_surface_m=0.5,
        velocity_ned_mps=(8.0, 4.0, 0.0),
    )
    horizontal, vertical, unc = _monte_carlo(model, look_down=45.0, n=2000, seed=11)
    inside = np.mean(horizontal <= unc.ce90_m)
    assert 0.85 <= inside <= 0.95, inside
    assert np.median(horizontal) <= 3.0
    assert 0.85 <= np.mean(vertical <= unc.le90_m) <= 0.95
    assert np.all(unc.ellipse_semi_major_m >= unc.ellipse_semi_minor_m)


@pytest.mark.parametrize("look_down", [20.0, 70.0])
def test_calibrated_for_elongated_ellipses(look_down: float) -> None:
    model = ErrorModel(sigma_horizontal_m=0.3, sigma_vertical_m=0.5, sigma_tilt_deg=0.2, sigma_heading_deg=1.2)
    horizontal, _, unc = _monte_carlo(model, look_down=look_down, n=1500, seed=int(look_down))
    assert np.median(unc.ellipse_semi_major_m / unc.ellipse_semi_minor_m) > 1.5
    assert 0.85 <= np.mean(horizontal <= unc.ce90_m) <= 0.95


def test_fix_near_horizon_has_undefined_uncertainty() -> None:
    pose = CameraPose.from_platform(59.9, 10.7, 100.0, Attitude(0, 0, 0), Attitude(0, 0, 0), "earth")
    pinhole = Intrinsics.from_hfov(1920, 1080, 62.0)
    v = pinhole.cy + pinhole.fy * np.tan(np.radians(0.4))  # just under the 0.32 deg horizon dip
    fix, unc = localize(pose, pinhole, [[pinhole.cx, v]], EllipsoidHeight(0.0), ErrorModel())
    assert fix.valid[0] and not unc.defined[0] and np.isinf(unc.ce90_m[0])


def test_slopes_couple_horizontal_errors_into_height() -> None:
    dlat, dlon = 1e-4, 2e-4
    la, _ = np.meshgrid(59.89 + np.arange(400) * dlat, 10.68 + np.arange(200) * dlon, indexing="ij")
    slope_grid = HeightGrid(50.0 + 2000.0 * (la - 59.9), 59.89, 10.68, dlat, dlon)  # ~1.8 % slope to the north
    pose = CameraPose.from_platform(59.9, 10.7, 150.0, Attitude(0, 0, 0), Attitude(0, -60.0, 0), "earth")
    model = ErrorModel(sigma_surface_m=0.0)
    _, flat = localize(pose, INTR, [[INTR.cx, INTR.cy]], EllipsoidHeight(50.0), model)
    fix, sloped = localize(pose, INTR, [[INTR.cx, INTR.cy]], slope_grid, model)
    assert fix.valid[0] and sloped.defined[0]
    assert flat.le90_m[0] < 1e-6 < sloped.le90_m[0]
