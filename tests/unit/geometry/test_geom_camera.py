"""Camera model: distortion inverse, projection, FOV/zoom, OpenCV agreement, calibration file."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest
from pydantic import ValidationError

from shared.geometry.camera import (
    CalibrationFile,
    Distortion,
    Intrinsics,
    distort_normalized,
    load_calibration,
    save_calibration,
    undistort_normalized,
)

BARREL = Distortion(k1=-0.28, k2=0.09, k3=-0.012, p1=0.0012, p2=-0.0008)
PINCUSHION = Distortion(k1=0.15, k2=0.02, k3=0.0, p1=-0.0005, p2=0.0007)


def _grid(intr: Intrinsics, n: int = 41) -> np.ndarray:
    u, v = np.meshgrid(np.linspace(-0.5, intr.width - 0.5, n), np.linspace(-0.5, intr.height - 0.5, n))
    return np.column_stack([u.ravel(), v.ravel()])


@pytest.mark.parametrize("dist", [BARREL, PINCUSHION, Distortion()])
def test_undistort_inverts_distort_to_1e12(dist: Distortion) -> None:
    intr = Intrinsics.from_hfov(1920, 1080, 80.0, dist)
    px = _grid(intr)
    xy_d = np.column_stack([(px[:, 0] - intr.cx) / intr.fx, (px[:, 1] - intr.cy) / intr.fy])
    xy = undistort_normalized(xy_d, dist)
    assert np.all(np.isfinite(xy))
    assert np.max(np.abs(distort_normalized(xy, dist) - xy_d)) < 1e-12


def test_projection_matches_opencv_and_rays_round_trip() -> None:
    intr = Intrinsics(1280, 720, 1000.0, 1002.5, 641.3, 358.2, BARREL)
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(-0.6, 0.6, 500), rng.uniform(-0.35, 0.35, 500), np.ones(500)])
    pts *= rng.uniform(2.0, 300.0, 500)[:, None]
    K, dist = intr.to_opencv()
    cv_uv, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), K, dist)
    uv = intr.project_camera(pts)
    assert np.max(np.abs(uv - cv_uv.reshape(-1, 2))) < 1e-8
    rays = intr.pixels_to_rays(uv)
    assert np.allclose(np.linalg.norm(rays, axis=1), 1.0)
    expected = pts / np.linalg.norm(pts, axis=1)[:, None]
    assert np.max(np.abs(rays - expected)) < 1e-12


def test_points_behind_or_beyond_fold_have_no_pixel() -> None:
    intr = Intrinsics.from_hfov(640, 480, 60.0, Distortion(k1=-0.3))
    r_max = intr.distortion.max_radius
    assert math.isclose(r_max, math.sqrt(1.0 / 0.9), rel_tol=1e-12)  # 1 + 3 k1 r^2 = 0
    uv = intr.project_camera([[0.0, 0.0, -5.0], [0.0, 0.0, 0.0], [1.2 * r_max, 0.0, 1.0], [0.1, 0.0, 1.0]])
    assert np.all(np.isnan(uv[:3]))
    assert np.all(np.isfinite(uv[3]))
    assert Distortion(k1=0.1).max_radius == math.inf


def test_fov_and_zoom() -> None:
    intr = Intrinsics.from_hfov(1920, 1080, 70.0)
    assert math.isclose(intr.hfov_deg, 70.0, abs_tol=1e-9)
    expected_v = 2 * math.degrees(math.atan(540 / intr.fy))
    assert math.isclose(intr.vfov_deg, expected_v, abs_tol=1e-9)
    z = intr.zoomed(4.0)
    assert math.isclose(z.fx, 4.0 * intr.fx)
    assert math.isclose(z.hfov_deg, 2 * math.degrees(math.atan(math.tan(math.radians(35.0)) / 4.0)), abs_tol=1e-9)
    assert z.hfov_deg < intr.hfov_deg
    with pytest.raises(ValueError):
        intr.zoomed(0.0)


def test_opencv_matrix_round_trip() -> None:
    intr = Intrinsics(1280, 720, 1000.0, 1001.0, 640.0, 360.0, BARREL)
    K, dist = intr.to_opencv()
    assert Intrinsics.from_opencv(K, dist, 1280, 720) == intr
    assert Intrinsics.from_opencv(K, np.r_[dist, 0.0, 0.0, 0.0], 1280, 720) == intr
    with pytest.raises(ValueError):
        Intrinsics.from_opencv(K, np.r_[dist, 0.1, 0.0, 0.0], 1280, 720)


def test_calibration_file_round_trip_and_validation(tmp_path) -> None:
    intr = Intrinsics(1280, 720, 1000.0, 1001.0, 640.0, 360.0, BARREL)
    path = tmp_path / "cam.json"
    save_calibration(path, CalibrationFile.from_intrinsics(intr, camera="uav1", rms_reprojection_px=0.21))
    loaded = load_calibration(path)
    assert loaded.intrinsics() == intr
    assert loaded.rms_reprojection_px == 0.21
    good = json.loads(path.read_text())
    for bad in ({"fx": -1.0}, {"cx": 5000.0}, {"unknown": 1}, {"format": "other"}):
        path.write_text(json.dumps({**good, **bad}))
        with pytest.raises(ValidationError):
            load_calibration(path)
    path.write_text(json.dumps(good).replace("1000.0", "NaN", 1))
    with pytest.raises(ValidationError):
        load_calibration(path)
