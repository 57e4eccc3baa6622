"""The detection service with real ONNX models: per-camera slicing, and a changed model file swapped in."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from services.detection.config import CameraDetection, DetectionSettings
from services.detection.registry import detector_files
from services.detection.service import DetectionService
from services.detection.slicing import SlicingConfig
from shared.contracts.base import Message
from shared.contracts.common import ObjectClass
from tests.unit.detection.detection_onnx_builders import bright_spot_model, constant_model
from tests.unit.detection.test_service import NOW, pending

NAMES = "{0: 'person', 1: 'vehicle'}"


class Clock:
    def __init__(self) -> None:
        self.now = NOW

    def __call__(self) -> float:
        return self.now


def test_slicing_is_chosen_per_camera(tmp_path: Path) -> None:
    model = bright_spot_model(tmp_path / "spots.onnx")
    image = np.zeros((2160, 3840, 3), np.uint8)
    image[1250:1270, 1900:1920] = 255  # a 20 px object
    slicing = SlicingConfig(tile=(640, 640), overlap=64)
    settings = DetectionSettings(
        default=CameraDetection(detector=str(model)),
        cameras={"uav1/zoom": CameraDetection(detector=str(model), slicing=slicing)},
        threads=1,
    )
    out: list[tuple[str, Message]] = []
    svc = DetectionService(settings, lambda t, m: out.append((t, m)), clock=lambda: NOW)
    by_camera = {m.frame.camera: m for m in svc.process([pending("zoom", image=image), pending("wide", image=image)])}
    assert by_camera["wide"].detections == []
    (found,) = by_camera["zoom"].detections
    assert found.label == ObjectClass.PERSON
    assert ((found.box.x1 + found.box.x2) / 2, (found.box.y1 + found.box.y2) / 2) == pytest.approx((1910, 1260), abs=3)


def write_model(path: Path, cls: int) -> None:
    """Write (atomically, as the how-to says) a model that finds one box of class ``cls``."""
    out = np.zeros((1, 6, 4), np.float32)
    out[0, :4, 0] = (34 * 1.2, 30 * 1.2 + 16, 8 * 1.2, 20 * 1.2)
    out[0, 4 + cls, 0] = 0.9
    staged = constant_model(path.with_suffix(".new"), {"output0": out}, ("batch", 1, 320, 384), {"names": NAMES})
    os.replace(staged, path)


def labels(svc: DetectionService, clock: Clock) -> list[ObjectClass]:
    """The labels found in a frame captured 0.1 s before the clock's time."""
    (message,) = svc.process([pending(age_s=NOW - clock.now + 0.1)])
    return [d.label for d in message.detections]


def test_a_changed_model_file_is_swapped_in_between_frames(tmp_path: Path) -> None:
    path = tmp_path / "camera_model.onnx"
    write_model(path, 0)
    clock = Clock()
    settings = DetectionSettings(default=CameraDetection(detector=str(path)), threads=1, reload_check_s=2.0)
    svc = DetectionService(settings, lambda t, m: None, clock=clock)
    assert labels(svc, clock) == [ObjectClass.PERSON]
    write_model(path, 1)
    clock.now += 1.0
    assert labels(svc, clock) == [ObjectClass.PERSON]  # not looked at yet
    clock.now += 1.0
    assert labels(svc, clock) == [ObjectClass.VEHICLE]
    assert svc.stats()["reloaded"] == 1
    path.write_bytes(b"half a model")  # a broken (or half-copied) file: the loaded model goes on
    clock.now += 2.0
    assert labels(svc, clock) == [ObjectClass.VEHICLE]
    clock.now += 2.0
    assert labels(svc, clock) == [ObjectClass.VEHICLE]
    assert svc.stats()["load_errors"] == 1  # tried once per change, not on every check
    write_model(path, 0)
    clock.now += 2.0
    assert labels(svc, clock) == [ObjectClass.PERSON]
    assert svc.stats()["reloaded"] == 2


def test_a_model_that_appears_later_is_used_and_reloading_can_be_off(tmp_path: Path) -> None:
    path = tmp_path / "later.onnx"
    clock = Clock()
    settings = DetectionSettings(default=CameraDetection(detector=str(path)))
    svc = DetectionService(settings, lambda t, m: None, clock=clock)
    assert svc.process([pending()]) == [] and svc.stats()["no_detector"] == 1
    write_model(path, 1)
    clock.now += 2.0
    assert labels(svc, clock) == [ObjectClass.VEHICLE]
    frozen = DetectionService(
        DetectionSettings(default=CameraDetection(detector=str(path)), reload_check_s=0), lambda t, m: None, clock=clock
    )
    assert labels(frozen, clock) == [ObjectClass.VEHICLE]
    write_model(path, 0)
    clock.now += 60.0
    assert labels(frozen, clock) == [ObjectClass.VEHICLE]


def test_the_files_a_detector_is_built_from(tmp_path: Path) -> None:
    config = tmp_path / "det.yaml"
    config.write_text("backend: yolo\nmodel: sub/m.onnx\n")
    assert detector_files(str(config)) == (config, tmp_path / "sub" / "m.onnx")
    assert detector_files("rgb", tmp_path) == (tmp_path / "rgb_detector.onnx",)
    assert detector_files("retinanet:/x/r.onnx") == (Path("/x/r.onnx"),)
    assert detector_files("obia") == ()


def test_slicing_settings_are_read_per_camera_and_checked() -> None:
    settings = DetectionSettings.model_validate({"cameras": {"uav1/rgb": {"slicing": {"tile": [1080, 1920]}}}})
    assert settings.camera("uav1", "rgb").slicing == SlicingConfig(tile=(1080, 1920), overlap=128)
    assert settings.camera("uav1", "ir").slicing is None
    with pytest.raises(ValueError, match="overlap"):
        DetectionSettings.model_validate({"cameras": {"uav1/rgb": {"slicing": {"tile": [100, 100], "overlap": 100}}}})
