"""The training side: heat-map targets, and the exported head read back by the platform's YOLOv8 decoder."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import onnx
import pytest

pytest.importorskip("torch")

import torch

from services.detection.yolo import YoloConfig, YoloDetector
from training.detection.data import build_targets
from training.detection.export import export_onnx
from training.detection.model import CentreNet


def test_targets_of_one_object_and_an_ignore_region() -> None:
    boxes = np.array([[40.0, 20.0, 52.0, 44.0], [250.0, 0.0, 300.0, 10.0]], np.float32)  # second: mostly outside
    t = build_targets(boxes, np.array([1, 0]), np.array([[0.0, 200.0, 16.0, 256.0]], np.float32), 256, 2)
    assert t.heat.shape == (2, 64, 64)
    # centre (46, 32) in stride-4 cells is (11.5, 8.0): the peak sits at cell (x 11, y 8), value exactly 1
    assert t.heat[1, 8, 11] == 1.0 and t.heat[1].max() == 1.0 and t.heat[0].max() == 0.0
    assert t.reg_mask.sum() == 1.0 and t.reg_mask[8, 11] == 1.0
    assert t.reg[:, 8, 11] == pytest.approx([0.5, 0.0, math.log(3.0), math.log(6.0)])
    assert t.weight[50:64, 0:4].max() == 0.0  # ignore region
    assert t.weight[0:3, 62:64].max() == 0.0  # the object cut by the edge is ignored, not a target
    assert t.weight[8, 11] == 1.0


class Fixed(CentreNet):
    """A CentreNet whose raw output is a given tensor (to check the export head's arithmetic)."""

    def __init__(self, raw: torch.Tensor) -> None:
        super().__init__(num_classes=2, in_channels=1)
        self.raw = torch.nn.Parameter(raw, requires_grad=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.raw.expand(x.shape[0], -1, -1, -1) + 0 * x.mean()


def test_exported_model_is_read_by_the_yolov8_decoder(tmp_path: Path) -> None:
    raw = torch.full((1, 6, 80, 96), -9.0)
    raw[:, 2:] = 0.0
    # a vehicle peak at cell (x 30, y 20), offset (0.25, 0.5), size exp(2) x exp(1.5) cells
    raw[0, 1, 20, 30] = 3.0
    raw[0, 1, 20, 31] = 2.0  # a weaker neighbour: not a local maximum, so its score is zeroed
    raw[0, 2:, 20, 30] = torch.tensor([0.25, 0.5, 2.0, 1.5])
    path = tmp_path / "m.onnx"
    export_onnx(Fixed(raw), path, 320, 384, {"names": "{0: 'person', 1: 'vehicle'}"})
    dims = onnx.load(str(path)).graph.output[0].type.tensor_type.shape.dim
    assert [d.dim_param or d.dim_value for d in dims] == ["batch", 6, 80 * 96]
    det = YoloDetector(YoloConfig(model=path, score_threshold=0.5))
    (found,) = det.detect_batch([np.zeros((512, 640), np.uint8)])
    assert det.layout == "yolov8" and len(found) == 1
    sx, sy = 384 / 640, 307 / 512  # 640x512 -> 384x307, 6 px padding on top
    cx, cy = (30.25 * 4) / sx, ((20.5 * 4) - 6) / sy
    w, h = math.exp(2.0) * 4 / sx, math.exp(1.5) * 4 / sy
    v = found[0]
    assert v.label == "vehicle" and v.score == pytest.approx(1 / (1 + math.exp(-3.0)), abs=1e-5)
    assert (v.x1, v.y1, v.x2, v.y2) == pytest.approx((cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2), abs=1e-2)


def _yolo_set(root: Path, name: str, boxes: list[str]) -> None:
    import cv2

    (root / name / "images").mkdir(parents=True)
    (root / name / "labels").mkdir(parents=True)
    cv2.imwrite(str(root / name / "images" / f"{name}_1.jpg"), np.zeros((40, 60, 3), np.uint8))
    (root / name / "labels" / f"{name}_1.txt").write_text("\n".join(boxes) + "\n")


def test_data_yaml_with_several_train_entries_loads_them_all(tmp_path: Path) -> None:
    from training.detection.sim_data import write_yaml
    from training.detection.train import load, resolve_data

    _yolo_set(tmp_path / "train_a", "seq", ["0 0.5 0.5 0.1 0.2"])
    _yolo_set(tmp_path / "train_b", "seq", ["1 0.25 0.25 0.2 0.2", "0 0.7 0.7 0.1 0.1"])
    _yolo_set(tmp_path / "val", "seq", ["1 0.5 0.5 0.5 0.5"])
    path = write_yaml(tmp_path, ["train_a", "train_b"], "val")
    train, val = resolve_data(path)
    assert [s.images for s in train] == [tmp_path / "train_a/seq/images", tmp_path / "train_b/seq/images"]
    samples = load(train)
    assert [[b.label for b in s.objects] for s in samples] == [["person"], ["vehicle", "person"]]
    (only,) = load(val)
    assert only.objects[0].label == "vehicle"
    assert (only.objects[0].x1, only.objects[0].x2) == pytest.approx((15.0, 45.0))


def test_crops_move_the_image_exactly_as_the_boxes() -> None:
    from training.detection.data import CropSampler

    image = np.full((120, 160, 3), 114, np.uint8)  # the padding's grey: only the square stands out
    image[50:56, 70:74] = 250
    sampler = CropSampler.__new__(CropSampler)
    sampler.channels, sampler.classes = 3, ["person", "vehicle"]
    sampler.images = [image]
    sampler.boxes = [np.array([[70.0, 50.0, 74.0, 56.0]], np.float32)]
    sampler.labels = [np.array([0])]
    sampler.ignores = [np.zeros((0, 4), np.float32)]
    checked = 0
    for seed in range(16):
        crop, targets = sampler.crop(0, np.random.default_rng(seed), 64, 1.25, 1.2)
        if not targets.reg_mask.any():
            continue  # the square fell outside this crop
        checked += 1
        (iy,), (ix,) = np.nonzero(targets.reg_mask)
        dx, dy = targets.reg[0, iy, ix], targets.reg[1, iy, ix]
        box_cx, box_cy = (ix + dx) * 4, (iy + dy) * 4  # the box centre the targets encode, crop pixels
        grey = crop[:, :, 0].astype(np.float64)
        weight = np.clip(grey - np.median(grey), 0, None)
        ys, xs = np.mgrid[0 : grey.shape[0], 0 : grey.shape[1]] + 0.5  # pixel centres in edge coordinates
        assert (weight * xs).sum() / weight.sum() == pytest.approx(box_cx, abs=0.1)
        assert (weight * ys).sum() / weight.sum() == pytest.approx(box_cy, abs=0.1)
    assert checked >= 8
