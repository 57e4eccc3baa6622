"""The tracker factory: every built-in tracker follows a target; model trackers need their files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper

from evaluation.tracking import synthetic
from services.tracking.boxes import iou
from services.tracking.goturn import INPUT_SIZE
from services.tracking.trackers import (
    BUILTIN_KINDS,
    MODEL_FILES,
    TrackerKind,
    TrackerModels,
    TrackerUnavailable,
    UnknownTrackerKind,
    available_kinds,
    create_tracker,
    parse_kind,
)

SEQUENCE = synthetic.single_target(n_frames=25)
ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("kind", BUILTIN_KINDS, ids=[k.value for k in BUILTIN_KINDS])
def test_builtin_tracker_follows_a_moving_textured_rectangle(kind: TrackerKind) -> None:
    # MIL and Boosting sample at random from OpenCV's per-thread generators, whose state depends on what the
    # process ran before: a fresh process with one OpenCV thread and a fixed seed makes the run repeatable.
    script = (
        "import cv2; cv2.setNumThreads(1); cv2.setRNGSeed(0)\n"
        "from tests.unit.tracking.test_tracking_trackers import _follow\n"
        "from shared.contracts.tracks import TrackerKind\n"
        f"_follow(TrackerKind({kind.value!r}))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], check=False, cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]


def _follow(kind: TrackerKind) -> None:
    truth = SEQUENCE.boxes[1]
    tracker = create_tracker(kind)
    assert truth[0] is not None
    tracker.init(SEQUENCE.frames[0], truth[0])
    good = 0
    for frame, expected in zip(SEQUENCE.frames[1:], truth[1:], strict=True):
        assert expected is not None
        ok, box, confidence = tracker.update(frame)
        assert confidence is None
        good += ok and iou(box, expected) > 0.5
    assert good >= 0.8 * (len(SEQUENCE.frames) - 1)


def test_kind_names_are_parsed_ignoring_case() -> None:
    assert parse_kind("medianflow") is TrackerKind.MEDIANFLOW
    assert parse_kind(" CSRT ") is TrackerKind.CSRT
    assert parse_kind("vit") is TrackerKind.VIT
    with pytest.raises(UnknownTrackerKind, match="known kinds: CSRT"):
        parse_kind("siamfc")


def test_without_model_files_only_the_builtin_trackers_are_available() -> None:
    assert available_kinds(TrackerModels()) == list(BUILTIN_KINDS)


@pytest.mark.parametrize("kind", list(MODEL_FILES), ids=[k.value for k in MODEL_FILES])
def test_model_tracker_without_files_names_every_missing_file(kind: TrackerKind) -> None:
    with pytest.raises(TrackerUnavailable) as info:
        create_tracker(kind, TrackerModels())
    for field in MODEL_FILES[kind]:
        assert f"models.{field}" in str(info.value)
        assert f"INUS_TRACKING_MODELS__{field.upper()}" in str(info.value)


def test_model_path_that_does_not_exist_is_named(tmp_path: Path) -> None:
    missing = tmp_path / "vit.onnx"
    with pytest.raises(TrackerUnavailable, match=r"no file at .*vit\.onnx"):
        create_tracker(TrackerKind.VIT, TrackerModels(vit_net=missing))


@pytest.mark.parametrize(("kind", "field"), [(TrackerKind.VIT, "vit_net"), (TrackerKind.GOTURN, "goturn")])
def test_unreadable_model_file_is_reported(tmp_path: Path, kind: TrackerKind, field: str) -> None:
    garbage = tmp_path / "model.onnx"
    garbage.write_bytes(b"not an onnx model")
    with pytest.raises(TrackerUnavailable, match="could not load"):
        create_tracker(kind, TrackerModels(**{field: garbage}))


def _constant_goturn(path: Path, box: list[float]) -> Path:
    """An ONNX model with GOTURN's inputs that always answers ``box`` (x1, y1, x2, y2 in tenths of the crop)."""
    shape = [1, 3, INPUT_SIZE, INPUT_SIZE]
    nodes = [
        helper.make_node("ReduceMean", ["target"], ["m1"], keepdims=0),
        helper.make_node("ReduceMean", ["search"], ["m2"], keepdims=0),
        helper.make_node("Add", ["m1", "m2"], ["m"]),
        helper.make_node("Mul", ["m", "zero"], ["z"]),
        helper.make_node("Add", ["z", "box"], ["out"]),
    ]
    graph = helper.make_graph(
        nodes,
        "goturn_stand_in",
        [helper.make_tensor_value_info(n, TensorProto.FLOAT, shape) for n in ("target", "search")],
        [helper.make_tensor_value_info("out", TensorProto.FLOAT, [1, 4])],
        initializer=[
            helper.make_tensor("zero", TensorProto.FLOAT, [], [0.0]),
            helper.make_tensor("box", TensorProto.FLOAT, [1, 4], box),
        ],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, str(path))
    return path


def test_goturn_maps_the_network_answer_back_to_the_frame(tmp_path: Path) -> None:
    # The answer (3.5, 2.5, 8.5, 7.5) is the previous box moved right by a tenth of the 2x crop.
    model = _constant_goturn(tmp_path / "goturn.onnx", [3.5, 2.5, 8.5, 7.5])
    tracker = create_tracker("goturn", TrackerModels(goturn=model))
    frame = np.zeros((120, 160, 3), dtype=np.uint8)
    tracker.init(frame, (40.0, 30.0, 20.0, 10.0))
    ok, box, confidence = tracker.update(frame)
    assert ok and confidence is None
    assert box == pytest.approx((44.0, 30.0, 20.0, 10.0))
    ok, box, _ = tracker.update(frame)
    assert box == pytest.approx((48.0, 30.0, 20.0, 10.0))
    assert TrackerKind.GOTURN in available_kinds(TrackerModels(goturn=model))
