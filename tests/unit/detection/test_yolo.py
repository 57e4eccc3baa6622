"""The YOLO decoder on constructed ONNX models of each output layout, with letterbox un-mapping."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from services.detection.onnx_detector import MAX_NMS_INPUT
from services.detection.registry import build_detector
from services.detection.yolo import ANCHORS_P3_P5, YoloConfig, YoloDetector, decode, recognise_layout
from tests.unit.detection.detection_onnx_builders import constant_model, logit

NAMES = "{0: 'person', 1: 'car'}"
# Boxes in a 640x480 image; letterboxed into 320x320 the scale is 0.5 and the padding 40 px top and bottom.
A = (100.0, 120.0, 300.0, 280.0)  # car 0.9
B = (110.0, 120.0, 310.0, 280.0)  # car 0.6, IoU 0.905 with A: suppressed
C = A  # person 0.7, same box as A but another class: kept unless NMS is class-agnostic
D = (400.0, 300.0, 480.0, 400.0)  # person 0.8
E = (10.0, 10.0, 50.0, 50.0)  # person 0.1: under the threshold
ROWS = [(A, 1, 0.9), (B, 1, 0.6), (C, 0, 0.7), (D, 0, 0.8), (E, 0, 0.1)]
EXPECTED = [(A, 1, 0.9), (D, 0, 0.8), (C, 0, 0.7)]


def to_input_xywh(box: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    x1, y1, x2, y2 = (box[0] * 0.5, box[1] * 0.5 + 40, box[2] * 0.5, box[3] * 0.5 + 40)
    return (x1 + x2) / 2, (y1 + y2) / 2, x2 - x1, y2 - y1


def v8_array(n: int = 8) -> np.ndarray:
    out = np.zeros((1, 6, n), np.float32)
    for i, (box, cls, score) in enumerate(ROWS):
        out[0, :4, i] = to_input_xywh(box)
        out[0, 4 + cls, i] = score
    return out


def v5_array(n: int = 8) -> np.ndarray:
    out = np.zeros((1, n, 7), np.float32)
    for i, (box, cls, score) in enumerate(ROWS):
        out[0, i, :4] = to_input_xywh(box)
        out[0, i, 4] = 0.95
        out[0, i, 5 + cls] = score / 0.95
        out[0, i, 5 + (1 - cls)] = 0.05
    return out


def image() -> np.ndarray:
    return np.zeros((480, 640, 3), np.uint8)


def assert_expected(found: list, expected: list = EXPECTED, labels: tuple[str, str] = ("person", "car")) -> None:
    assert len(found) == len(expected)
    for det, (box, cls, score) in zip(found, expected, strict=True):
        assert (det.x1, det.y1, det.x2, det.y2) == pytest.approx(box, abs=1e-3)
        assert det.class_id == cls
        assert det.label == labels[cls]
        assert det.score == pytest.approx(score, abs=1e-5)


def detector(path: Path, **kw: object) -> YoloDetector:
    return YoloDetector(YoloConfig(model=path, **kw))


def test_yolov8_layout_decodes_boxes_and_unmaps_letterbox(tmp_path: Path) -> None:
    path = constant_model(tmp_path / "v8.onnx", {"output0": v8_array()}, metadata={"names": NAMES})
    det = detector(path)
    assert_expected(det.detect(image()))
    assert det.layout == "yolov8"


def test_yolov5_layout_multiplies_objectness(tmp_path: Path) -> None:
    path = constant_model(tmp_path / "v5.onnx", {"output0": v5_array()}, metadata={"names": NAMES})
    det = detector(path)
    assert_expected(det.detect(image()))
    assert det.layout == "yolov5"


def test_transposed_yolov8_layout(tmp_path: Path) -> None:
    path = constant_model(tmp_path / "v8t.onnx", {"output0": v8_array().transpose(0, 2, 1)}, metadata={"names": NAMES})
    det = detector(path)
    assert_expected(det.detect(image()))
    assert det.layout == "yolov8_transposed"


def test_layout_recognised_without_class_names() -> None:
    assert recognise_layout([v8_array()], None) == ("yolov8", 0)
    assert recognise_layout([v5_array()], None) == ("yolov5", 0)
    with pytest.raises(ValueError, match="no YOLO layout"):
        recognise_layout([np.zeros((1, 9, 9))], 80)


def test_class_names_from_config_override_metadata_and_default_to_ids(tmp_path: Path) -> None:
    path = constant_model(tmp_path / "v8.onnx", {"output0": v8_array()})
    assert_expected(detector(path).detect(image()), labels=("0", "1"))
    assert_expected(detector(path, classes=["pedestrian", "vehicle"]).detect(image()), labels=("pedestrian", "vehicle"))


def test_class_agnostic_nms_and_threshold(tmp_path: Path) -> None:
    path = constant_model(tmp_path / "v8.onnx", {"output0": v8_array()}, metadata={"names": NAMES})
    assert_expected(detector(path, class_agnostic_nms=True).detect(image()), EXPECTED[:2])
    low = detector(path, score_threshold=0.05).detect(image())
    assert [round(d.score, 2) for d in low] == [0.9, 0.8, 0.7, 0.1]


def test_metadata_threshold_is_the_default(tmp_path: Path) -> None:
    meta = {"names": NAMES, "score_threshold": "0.75"}
    path = constant_model(tmp_path / "v8.onnx", {"output0": v8_array()}, metadata=meta)
    det = detector(path)
    assert det.score_threshold == 0.75
    assert_expected(det.detect(image()), EXPECTED[:2])


def test_batch_of_different_sizes_maps_each_image(tmp_path: Path) -> None:
    path = constant_model(tmp_path / "v8.onnx", {"output0": v8_array()}, metadata={"names": NAMES})
    square = np.zeros((320, 320), np.uint8)  # grey, no scaling: boxes stay in input pixels
    first, second, third = detector(path).detect_batch([image(), square, image()])
    assert_expected(first)
    assert_expected(third)
    x, y, w, h = to_input_xywh(A)
    assert (second[0].x1, second[0].y1, second[0].x2, second[0].y2) == pytest.approx(
        (x - w / 2, y - h / 2, x + w / 2, y + h / 2), abs=1e-3
    )


def test_fixed_batch_model_runs_images_one_by_one(tmp_path: Path) -> None:
    path = constant_model(
        tmp_path / "v8.onnx", {"output0": v8_array()}, input_shape=(1, 1, 320, 320), metadata={"names": NAMES}
    )
    det = detector(path)
    results = det.detect_batch([image(), image()])
    assert det.model.channels == 1
    for found in results:
        assert_expected(found)


def grid_outputs(formula: str, five_d: bool) -> dict[str, np.ndarray]:
    """Three raw grids for a 320 input (strides 8, 16, 32) with A on level 1 anchor 1, D on level 0 anchor 2."""
    c = 2
    grids = [np.full((1, 3, s, s, 5 + c), -30.0, np.float32) for s in (40, 20, 10)]
    for g in grids:
        g[..., 5:] = logit(0.05)

    def encode(level: int, anchor: int, box: tuple[float, ...], cls: int) -> None:
        stride = (8, 16, 32)[level]
        aw, ah = ANCHORS_P3_P5[level][2 * anchor : 2 * anchor + 2]
        cx, cy, w, h = to_input_xywh(box)  # type: ignore[arg-type]
        gx, gy = int(cx // stride), int(cy // stride)
        fx, fy = cx / stride - gx, cy / stride - gy
        cell = grids[level][0, anchor, gy, gx]
        if formula == "v5":
            cell[0], cell[1] = logit((fx + 0.5) / 2), logit((fy + 0.5) / 2)
            cell[2], cell[3] = logit(np.sqrt(w / aw) / 2), logit(np.sqrt(h / ah) / 2)
        else:
            cell[0], cell[1] = logit(fx), logit(fy)
            cell[2], cell[3] = np.log(w / aw), np.log(h / ah)
        cell[4] = logit(0.95)
        cell[5 + cls] = logit(0.9 / 0.95 if cls == 1 else 0.8 / 0.95)

    encode(1, 1, A, 1)
    encode(0, 2, D, 0)
    if five_d:
        return {f"p{i}": g for i, g in enumerate(grids)}
    return {f"p{i}": g.transpose(0, 1, 4, 2, 3).reshape(1, 3 * 7, g.shape[2], g.shape[3]) for i, g in enumerate(grids)}


@pytest.mark.parametrize(("formula", "five_d"), [("v5", False), ("v3", True)])
def test_raw_anchor_grids(tmp_path: Path, formula: str, five_d: bool) -> None:
    outputs = grid_outputs(formula, five_d)
    reordered = dict(reversed(list(outputs.items())))  # the decoder orders levels by grid size itself
    path = constant_model(tmp_path / "grid.onnx", reordered, metadata={"names": NAMES})
    det = detector(path, grid_formula=formula)
    assert_expected(det.detect(image()), EXPECTED[:2])
    assert det.layout == "grid"


def test_grid_decode_needs_matching_anchor_levels() -> None:
    grids = list(grid_outputs("v5", False).values())
    with pytest.raises(ValueError, match="anchor levels"):
        decode(grids, 2, "grid", (320, 320), anchors=ANCHORS_P3_P5[:2])


def test_user_model_loads_from_a_config_file(tmp_path: Path) -> None:
    constant_model(tmp_path / "mine.onnx", {"output0": v5_array()})
    config = {"backend": "yolo", "model": "mine.onnx", "classes": ["person", "car"], "score_threshold": 0.65}
    (tmp_path / "mine.yaml").write_text(yaml.safe_dump(config))
    det = build_detector(str(tmp_path / "mine.yaml"))
    assert det.name == "mine"
    assert_expected(det.detect(image()), EXPECTED)
    det2 = build_detector(f"yolo:{tmp_path / 'mine.onnx'}")
    assert det2.score_threshold == 0.25


def test_nms_input_is_capped_to_the_best_candidates(tmp_path: Path) -> None:
    n = MAX_NMS_INPUT + 500
    out = np.zeros((1, 6, n), np.float32)
    cells = np.arange(n)
    out[0, 0], out[0, 1] = (cells % 80) * 4 + 2, (cells // 80) * 4 + 2  # 2x2 boxes on a 4 px grid: disjoint
    out[0, 2:4] = 2.0
    scores = np.linspace(0.3, 1.0, n).astype(np.float32)
    out[0, 4] = scores
    path = constant_model(tmp_path / "many.onnx", {"output0": out}, input_shape=("batch", 1, 320, 320))
    found = detector(path, max_detections=n).detect(np.zeros((320, 320), np.uint8))
    assert len(found) == MAX_NMS_INPUT
    assert min(d.score for d in found) == pytest.approx(scores[500])


def test_explicit_layout_must_fit_the_outputs() -> None:
    xywh, scores, layout = decode([v8_array()], None, "yolov8", (320, 320))
    assert layout == "yolov8" and xywh.shape == (1, 8, 4) and scores.shape == (1, 8, 2)
    with pytest.raises(ValueError, match="3-D output"):
        decode([np.zeros((1, 21, 10, 10))], None, "yolov5", (320, 320))
