"""Digital zoom scales about the principal point, and the frame's field of view says so."""

from __future__ import annotations

import numpy as np
import pytest

from services.ingest.zoom import apply_digital_zoom, effective_camera, principal_point
from shared.contracts.common import CameraState
from shared.geometry.camera import Distortion, Intrinsics
from tests.unit.ingest.ingest_media import hfov


def test_a_pixel_lands_where_the_zoomed_camera_model_projects_it() -> None:
    intr = Intrinsics(width=320, height=240, fx=300.0, fy=300.0, cx=150.0, cy=110.0, distortion=Distortion(k1=-0.1))
    image = np.zeros((240, 320), np.uint8)
    image[130, 170] = 255  # 20 px right of and below the principal point
    zoomed = apply_digital_zoom(image, 2.0, *principal_point(intr, 320, 240))
    v, u = np.unravel_index(np.argmax(zoomed), zoomed.shape)
    assert (u, v) == (190, 150)
    point = np.array([[0.05, 0.05, 1.0]])
    assert np.allclose(
        intr.zoomed(2.0).project_camera(point) - [intr.cx, intr.cy],
        2.0 * (intr.project_camera(point) - [intr.cx, intr.cy]),
    )


def test_zoom_one_is_unchanged_and_uncalibrated_zoom_uses_the_centre() -> None:
    image = np.arange(12, dtype=np.uint8).reshape(3, 4)
    assert apply_digital_zoom(image, 1.0, 1.5, 1.0) is image
    assert principal_point(None, 640, 480) == (319.5, 239.5)


def test_effective_fov_from_telemetry_from_calibration_and_unknown() -> None:
    reported = CameraState(zoom=2.0, hfov_deg=30.0, vfov_deg=20.0)
    cam = effective_camera(reported, None, 3.0)
    assert cam is not None and cam.zoom == 6.0
    assert cam.hfov_deg == pytest.approx(hfov(3.0, 30.0)) and cam.vfov_deg == pytest.approx(hfov(3.0, 20.0))
    intr = Intrinsics.from_hfov(640, 480, 60.0)
    cam = effective_camera(None, intr, 2.0)
    assert cam is not None and cam.zoom == 2.0
    assert cam.hfov_deg == pytest.approx(intr.zoomed(2.0).hfov_deg)
    assert cam.hfov_deg == pytest.approx(hfov(2.0, 60.0), abs=0.05)
    assert effective_camera(None, None, 1.0) is None
    only_zoom = effective_camera(None, None, 4.0)
    assert only_zoom is not None and only_zoom.zoom == 4.0 and only_zoom.hfov_deg is None
