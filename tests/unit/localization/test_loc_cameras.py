"""Interior orientation of a frame: named calibration, configured file or lens, reported FOV and zoom."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from services.localization.cameras import CameraModels, UnknownCamera, scaled_to, zoom_for_hfov
from services.localization.config import CameraSettings
from shared.contracts.common import CameraState
from shared.contracts.frames import FrameRef
from shared.geometry.camera import Distortion, Intrinsics
from tests.unit.localization import loc_builders as b


def frame(calibration: str | None, camera: CameraState | None = None, size: tuple[int, int] = (1280, 720)) -> FrameRef:
    ref = b.frame_ref(b.pose(camera=camera), calibration=calibration)
    return ref.model_copy(update={"width": size[0], "height": size[1]})


def test_the_named_calibration_is_used_and_a_missing_one_refused(tmp_path: Path) -> None:
    b.write_calibration(tmp_path)
    models = CameraModels(b.settings(tmp_path))
    assert models.intrinsics(frame(b.CALIBRATION_ID)) == b.LENS
    with pytest.raises(UnknownCamera, match="not found"):
        models.intrinsics(frame("other-lens"))
    with pytest.raises(UnknownCamera, match="plain file name"):
        models.intrinsics(frame("../" + b.CALIBRATION_ID))
    with pytest.raises(UnknownCamera, match="no calibrations_dir"):
        CameraModels(b.settings(None)).intrinsics(frame(b.CALIBRATION_ID))


def test_a_broken_calibration_file_is_refused(tmp_path: Path) -> None:
    (tmp_path / "bad.json").write_text('{"format": "inus-camera-calibration", "width": 10}')
    with pytest.raises(UnknownCamera, match="cannot be used"):
        CameraModels(b.settings(tmp_path)).intrinsics(frame("bad"))


def test_configured_file_then_reported_fov_then_configured_lens(tmp_path: Path) -> None:
    path = b.write_calibration(tmp_path, name="fixed")
    with_file = b.settings(tmp_path, cameras={"uav1/rgb": CameraSettings(calibration_file=path)})
    assert CameraModels(with_file).intrinsics(frame(None)) == b.LENS
    reported = CameraModels(b.settings(tmp_path)).intrinsics(frame(None, CameraState(hfov_deg=50.0)))
    assert reported.distortion.is_zero and math.isclose(reported.hfov_deg, 50.0)
    lens = b.settings(tmp_path, cameras={"uav1/rgb": CameraSettings(hfov_deg=60.0)})
    zoomed = CameraModels(lens).intrinsics(frame(None, CameraState(zoom=2.0)))
    assert math.isclose(zoomed.fx, Intrinsics.from_hfov(1280, 720, 60.0).fx * 2.0)
    with pytest.raises(UnknownCamera, match="no interior orientation"):
        CameraModels(b.settings(tmp_path)).intrinsics(frame(None, CameraState(zoom=2.0)))


def test_zoom_scales_a_calibration_taken_at_its_own_zoom(tmp_path: Path) -> None:
    path = b.write_calibration(tmp_path, name="z2")
    settings = b.settings(tmp_path, cameras={"uav1/rgb": CameraSettings(calibration_file=path, calibration_zoom=2.0)})
    models = CameraModels(settings)
    at_six = models.intrinsics(frame(None, CameraState(zoom=6.0)))
    assert math.isclose(at_six.fx, b.LENS.fx * 3.0) and at_six.distortion == b.LENS.distortion
    by_fov = models.intrinsics(frame(None, CameraState(hfov_deg=30.0)))
    assert math.isclose(by_fov.hfov_deg, 30.0, abs_tol=1e-9)
    assert math.isclose(zoom_for_hfov(b.LENS, b.LENS.hfov_deg), 1.0, rel_tol=1e-9)


def test_a_calibration_is_rescaled_to_a_downscaled_frame(tmp_path: Path) -> None:
    """The same ray through the same scene point at full and at half resolution."""
    b.write_calibration(tmp_path)
    half = CameraModels(b.settings(tmp_path)).intrinsics(frame(b.CALIBRATION_ID, size=(640, 360)))
    points = np.array([[0.3, -0.2, 1.0], [-0.5, 0.25, 1.0], [0.0, 0.0, 1.0]])
    full_px = b.LENS.project_camera(points)
    half_px = half.project_camera(points)
    assert np.allclose((full_px + 0.5) / 2.0 - 0.5, half_px, atol=1e-9)  # pixel centres at integers
    with pytest.raises(UnknownCamera, match="aspect ratio"):
        scaled_to(b.LENS, 640, 480)


def test_distortion_survives_rescaling() -> None:
    lens = Intrinsics(1000, 500, 800.0, 810.0, 510.0, 240.0, Distortion(k1=-0.1, p1=1e-3))
    assert scaled_to(lens, 500, 250).distortion == lens.distortion
    assert scaled_to(lens, 1000, 500) is lens
