"""The RetinaNet backend on constructed ONNX models: anchors, delta decoding, both output layouts."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from services.detection.preprocess import PreprocessConfig
from services.detection.retinanet import RetinaNetConfig, RetinaNetDetector, base_anchors, decode_deltas, level_anchors
from tests.unit.detection.detection_onnx_builders import constant_model, logit

GRIDS = [32, 16, 8, 4, 2]  # a 256x256 input at strides 8..128
A = 9
C = 3


def test_base_anchors_follow_ratio_then_size_order() -> None:
    base = base_anchors([32, 40, 50], [0.5, 1.0, 2.0], rounded=True)
    assert base.shape == (9, 4)
    # ratio 0.5 (h/w), size 32: w = 32 / sqrt(0.5) = 45.25, h = 32 * sqrt(0.5) = 22.63
    assert base[0].tolist() == [-23.0, -11.0, 23.0, 11.0]
    assert base[4].tolist() == [-20.0, -20.0, 20.0, 20.0]  # ratio 1, size 40
    assert base[8].tolist() == [-18.0, -35.0, 18.0, 35.0]  # ratio 2, size 50: w 35.36, h 70.71


def test_level_anchors_are_location_major() -> None:
    base = np.array([[-1.0, -1.0, 1.0, 1.0], [-2.0, -2.0, 2.0, 2.0]])
    anchors = level_anchors(base, 8, 2, 3, offset=0.0)
    assert anchors.shape == (12, 4)
    assert anchors[1].tolist() == [-2.0, -2.0, 2.0, 2.0]  # location (0, 0), second anchor
    assert anchors[2].tolist() == [7.0, -1.0, 9.0, 1.0]  # location (0, 1)
    assert anchors[6].tolist() == [-1.0, 7.0, 1.0, 9.0]  # location (1, 0)
    assert level_anchors(base, 8, 1, 1, offset=0.5)[0].tolist() == [3.0, 3.0, 5.0, 5.0]


def test_decode_deltas_by_hand() -> None:
    anchors = np.array([[36.0, 20.0, 76.0, 60.0]])
    box = decode_deltas(np.array([[0.1, -0.2, math.log(1.5), 0.0]]), anchors, (1.0, 1.0, 1.0, 1.0))
    assert box[0] == pytest.approx([30.0, 12.0, 90.0, 52.0])
    weighted = decode_deltas(np.array([[1.0, -2.0, 5 * math.log(1.5), 0.0]]), anchors, (10.0, 10.0, 5.0, 5.0))
    assert weighted[0] == pytest.approx([30.0, 12.0, 90.0, 52.0])


def flat_index(level: int, y: int, x: int, anchor: int) -> int:
    offset = sum(g * g * A for g in GRIDS[:level])
    return offset + (y * GRIDS[level] + x) * A + anchor


def heads() -> tuple[np.ndarray, np.ndarray]:
    """Concatenated deltas [1, N, 4] and logits [1, N, C] with two objects encoded.

    Object 1: level 0, location (y=5, x=7), anchor 4 (ratio 1, size 40) = (36, 20, 76, 60) in input pixels,
    deltas (0.1, -0.2, log 1.5, 0) -> (30, 12, 90, 52), class 2 at 0.95; also class 0 at 0.6 (multi-label).
    Object 2: level 2 (stride 32), location (y=3, x=2), anchor 1 (ratio 0.5, size 161): centre (64, 96),
    zero deltas, class 1 at 0.8.
    """
    n = sum(g * g for g in GRIDS) * A
    deltas = np.zeros((1, n, 4), np.float32)
    logits = np.full((1, n, C), -10.0, np.float32)
    i = flat_index(0, 5, 7, 4)
    deltas[0, i] = (0.1, -0.2, math.log(1.5), 0.0)
    logits[0, i, 2] = logit(0.95)
    logits[0, i, 0] = logit(0.6)
    logits[0, flat_index(2, 3, 2, 1), 1] = logit(0.8)
    return deltas, logits


def expected_object_2() -> list[float]:
    w, h = round(161 / math.sqrt(0.5) / 2), round(161 * math.sqrt(0.5) / 2)
    return [64.0 - w, 96.0 - h, 64.0 + w, 96.0 + h]


def detector(path: Path, **kw: object) -> RetinaNetDetector:
    preprocess = PreprocessConfig(mean=(0.0, 0.0, 0.0), std=(1.0, 1.0, 1.0))
    return RetinaNetDetector(RetinaNetConfig(model=path, classes=["a", "b", "c"], preprocess=preprocess, **kw))


def check(found: list, scale: float = 1.0) -> None:
    assert [(d.label, round(d.score, 4)) for d in found] == [("c", 0.95), ("b", 0.8), ("a", 0.6)]
    assert [found[0].x1, found[0].y1, found[0].x2, found[0].y2] == pytest.approx([v * scale for v in (30, 12, 90, 52)])
    # object 2 is clipped to the image
    x1, y1, x2, y2 = (v * scale for v in expected_object_2())
    limit = 256 * scale
    assert [found[1].x1, found[1].y1, found[1].x2, found[1].y2] == pytest.approx(
        [max(x1, 0), max(y1, 0), min(x2, limit), min(y2, limit)]
    )


def test_concatenated_heads(tmp_path: Path) -> None:
    deltas, logits = heads()
    path = constant_model(
        tmp_path / "r.onnx", {"cls_logits": logits, "bbox_regression": deltas}, input_shape=(1, 3, 256, 256)
    )
    check(detector(path).detect(np.zeros((256, 256, 3), np.uint8)))
    check(detector(path).detect(np.zeros((512, 512), np.uint8)), scale=2.0)


def test_per_level_heads(tmp_path: Path) -> None:
    deltas, logits = heads()
    outputs: dict[str, np.ndarray] = {}
    start = 0
    for level, g in enumerate(GRIDS):
        count = g * g * A
        d = deltas[0, start : start + count].reshape(g, g, A, 4).transpose(2, 3, 0, 1).reshape(1, A * 4, g, g)
        s = logits[0, start : start + count].reshape(g, g, A, C).transpose(2, 3, 0, 1).reshape(1, A * C, g, g)
        outputs[f"head_out_{level}_a"] = s  # unhelpful names: told apart by channel count
        outputs[f"head_out_{level}_b"] = d
        start += count
    path = constant_model(tmp_path / "levels.onnx", outputs, input_shape=(1, 3, 256, 256))
    check(detector(path).detect(np.zeros((256, 256, 3), np.uint8)))


def test_anchor_count_mismatch_is_reported(tmp_path: Path) -> None:
    deltas, logits = heads()
    path = constant_model(
        tmp_path / "r.onnx", {"bbox_regression": deltas, "cls_logits": logits}, input_shape=(1, 3, 256, 256)
    )
    with pytest.raises(ValueError, match="anchors"):
        detector(path, strides=[8, 16, 32, 64], sizes=[[32, 40, 50]] * 4).detect(np.zeros((256, 256, 3), np.uint8))


def test_probability_outputs_and_threshold(tmp_path: Path) -> None:
    deltas, logits = heads()
    probs = 1 / (1 + np.exp(-logits))
    path = constant_model(tmp_path / "p.onnx", {"boxes": deltas, "scores": probs}, input_shape=(1, 3, 256, 256))
    found = detector(path, logits=False, score_threshold=0.7).detect(np.zeros((256, 256, 3), np.uint8))
    assert [d.label for d in found] == ["c", "b"]
