"""Detectors by name, the default choice per frame kind, and image checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from services.detection.detector import Detector, check_image, is_grey
from services.detection.obia import ObiaDetector
from services.detection.registry import build_detector, default_detector_name


def test_names() -> None:
    obia = build_detector("obia")
    assert isinstance(obia, ObiaDetector) and isinstance(obia, Detector)
    with pytest.raises(ValueError, match="unknown detector"):
        build_detector("nonsense")
    with pytest.raises(FileNotFoundError, match="rgb"):
        build_detector("rgb", models_dir=Path("/nonexistent"))


def test_obia_config_file(tmp_path: Path) -> None:
    (tmp_path / "hot.yaml").write_text(yaml.safe_dump({"backend": "obia", "threshold": 200, "dilation_px": 5}))
    det = build_detector(str(tmp_path / "hot.yaml"))
    assert isinstance(det, ObiaDetector) and det.config.threshold == 200 and det.name == "hot"
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump({"backend": "obia", "thresh": 200}))
    with pytest.raises(ValueError, match="thresh"):
        build_detector(str(tmp_path / "bad.yaml"))


def test_default_detector_by_frame_kind() -> None:
    grey = np.zeros((8, 8), np.uint8)
    assert default_detector_name(grey) == "thermal"
    assert default_detector_name(np.repeat(grey[:, :, None], 3, axis=2)) == "thermal"
    colour = np.zeros((8, 8, 3), np.uint8)
    colour[..., 2] = 200
    assert default_detector_name(colour) == "rgb"
    assert is_grey(np.zeros((8, 8, 1), np.uint8))
    jpeg_grey = np.full((8, 8, 3), 100, np.uint8)
    jpeg_grey[..., 1] = 101  # JPEG rounding of a grey picture
    assert is_grey(jpeg_grey) and not is_grey(jpeg_grey, tolerance=0)


def test_check_image_refuses_bad_input() -> None:
    with pytest.raises(ValueError, match="uint8"):
        check_image(np.zeros((4, 4), np.float32))
    with pytest.raises(ValueError, match="HxW"):
        check_image(np.zeros((4, 4, 4), np.uint8))
    with pytest.raises(ValueError, match="empty"):
        check_image(np.zeros((0, 4), np.uint8))
    assert check_image(np.zeros((4, 4, 1), np.uint8)).shape == (4, 4)
