"""CM, CR, Q and AP on hand-made cases, the threshold sweep, and the whole evaluation on synthetic frames."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from evaluation.detection import cli as eval_cli
from evaluation.detection.datasets import GtBox, Sample
from evaluation.detection.evaluate import (
    ClassTally,
    average_precision,
    best_threshold,
    evaluate,
    match_image,
    save_pr_plot,
    summarise,
)
from services.detection.classes import IGNORE
from services.detection.detector import RawDetection
from tests.unit.detection.detection_onnx_builders import bright_spot_model, constant_model


def det(box: tuple[float, float, float, float], score: float, label: str) -> RawDetection:
    return RawDetection(*box, score, 0, label)


def hand_case() -> dict[str, ClassTally]:
    sample = Sample(
        Path("x.png"),
        (
            GtBox(0, 0, 10, 10, "person", "Person"),
            GtBox(20, 20, 30, 30, "person", "Person"),
            GtBox(100, 0, 140, 20, "vehicle", "Car"),
            GtBox(50, 50, 100, 100, IGNORE, "DontCare"),
        ),
    )
    found = [
        det((0, 0, 10, 10), 0.9, "person"),  # TP
        det((1, 0, 11, 10), 0.8, "person"),  # its object is taken: FP
        det((20, 20, 30, 31), 0.7, "person"),  # IoU 0.91: TP
        det((60, 60, 70, 70), 0.6, "person"),  # inside the DontCare region: not counted
        det((200, 200, 210, 210), 0.5, "person"),  # FP
        det((100, 0, 140, 20), 0.4, "vehicle"),  # TP
        det((300, 0, 310, 10), 0.3, "car"),  # mapped to vehicle: FP
        det((0, 0, 10, 10), 0.95, "dog"),  # no platform class: dropped
    ]
    tallies: dict[str, ClassTally] = {}
    match_image(found, sample, ("person", "vehicle"), tallies)
    return tallies


def test_counts_and_ratios_by_hand() -> None:
    result = summarise(hand_case(), 0.0)
    assert (result["TP"], result["FP"], result["FN"]) == (3, 3, 0)
    assert (result["CM"], result["CR"], result["Q"]) == (1.0, 0.5, 0.5)
    person = result["per_class"]["person"]
    assert (person["TP"], person["FP"], person["FN"], person["GT"]) == (2, 2, 0, 2)
    assert person["AP50"] == pytest.approx(0.5 * 1.0 + 0.5 * (2 / 3))
    assert result["per_class"]["vehicle"]["AP50"] == pytest.approx(1.0)
    assert result["mAP50"] == pytest.approx((0.5 + 1 / 3 + 1.0) / 2)


def test_operating_threshold_changes_cm_cr_q_not_ap() -> None:
    result = summarise(hand_case(), 0.75)
    assert (result["TP"], result["FP"], result["FN"]) == (1, 1, 2)
    assert result["CM"] == pytest.approx(1 / 3) and result["CR"] == 0.5 and result["Q"] == 0.25
    vehicle = result["per_class"]["vehicle"]
    assert (vehicle["CM"], vehicle["CR"], vehicle["Q"]) == (0.0, None, 0.0)
    assert vehicle["AP50"] == pytest.approx(1.0)


def test_best_threshold_maximises_pooled_q() -> None:
    threshold, q = best_threshold(hand_case())
    assert threshold == 0.4 and q == pytest.approx(0.6)
    assert best_threshold(hand_case(), minimum=0.65) == (0.7, pytest.approx(0.5))


def test_average_precision_edge_cases() -> None:
    assert average_precision(np.array([], bool), 0) is None
    assert average_precision(np.array([], bool), 3) == 0.0
    assert average_precision(np.array([False, True]), 1) == pytest.approx(0.5)
    # precision is made monotone: the later, higher precision covers the dip
    assert average_precision(np.array([True, False, True, True]), 4) == pytest.approx(0.25 + 0.5 * 0.75)


def test_greedy_matching_gives_each_object_one_detection() -> None:
    sample = Sample(Path("y.png"), (GtBox(0, 0, 10, 10, "person", "p"), GtBox(6, 0, 16, 10, "person", "p")))
    found = [det((3, 0, 13, 10), 0.9, "person"), det((0, 0, 10, 10), 0.8, "person")]
    tallies: dict[str, ClassTally] = {}
    match_image(found, sample, ("person",), tallies)
    # the first detection takes the object it overlaps most (IoU 0.54 vs 0.54 tie -> first); the second
    # then finds its best object taken and matches the remaining one only if IoU >= 0.5 (it is 0.25): FP.
    assert tallies["person"].hits == [True, False]
    strict: dict[str, ClassTally] = {}
    match_image([det((0, 0, 10, 10), 0.9, "person")], sample, ("person",), strict, iou_threshold=0.95)
    assert strict["person"].hits == [True]


def write_frames(root: Path) -> tuple[Path, Path]:
    images, labels = root / "images", root / "annotations"
    images.mkdir(parents=True)
    labels.mkdir()
    one = np.full((240, 320), 60, np.uint8)
    one[20:40, 30:38] = 220  # person
    one[100:140, 150:190] = 240  # vehicle
    one[200:210, 280:290] = 250  # under a DontCare region
    cv2.imwrite(str(images / "f1.png"), one)
    two = np.full((240, 320), 60, np.uint8)
    two[50:60, 50:60] = 230  # hot, not annotated: FP
    cv2.imwrite(str(images / "f2.png"), two)
    objects = [
        ("Person", 30, 20, 38, 40),
        ("Car", 150, 100, 190, 140),
        ("DontCare", 270, 190, 300, 220),
        ("Person", 5, 200, 15, 230),
    ]
    xml = "".join(
        f"<object><name>{n}</name><bndbox><xmin>{a}</xmin><ymin>{b}</ymin><xmax>{c}</xmax><ymax>{d}</ymax></bndbox></object>"
        for n, a, b, c, d in objects
    )
    (labels / "f1.xml").write_text(f"<annotation>{xml}</annotation>")
    (labels / "f2.xml").write_text("<annotation></annotation>")
    return images, labels


def test_evaluate_obia_on_grey_frames_with_plot(tmp_path: Path) -> None:
    images, labels = write_frames(tmp_path)
    result = evaluate(images, labels, "voc", "obia", plot=tmp_path / "pr.png", progress=False)
    assert (result["TP"], result["FP"], result["FN"]) == (2, 1, 1)
    assert result["CM"] == pytest.approx(2 / 3) and result["CR"] == pytest.approx(2 / 3) and result["Q"] == 0.5
    assert result["images"] == 2 and result["detector"] == "obia"
    plot = cv2.imread(str(tmp_path / "pr.png"))
    assert plot is not None and plot.shape[0] > 300 and plot.shape[1] > 300
    assert json.loads(json.dumps(result))["per_class"]["person"]["GT"] == 2


def test_default_detector_for_grey_frames_is_the_thermal_model(tmp_path: Path) -> None:
    images, labels = write_frames(tmp_path)
    with pytest.raises(FileNotFoundError, match="thermal"):
        evaluate(images, labels, "voc", models_dir=tmp_path / "none", progress=False)
    models = tmp_path / "models"
    models.mkdir()
    out = np.zeros((1, 6, 4), np.float32)
    out[0, :4, 0] = (34 * 1.2, 30 * 1.2 + 16, 8 * 1.2, 20 * 1.2)  # f1's person in a 384x320 letterbox
    out[0, 4, 0] = 0.9
    meta = {"names": "{0: 'person', 1: 'vehicle'}"}
    constant_model(
        models / "thermal_detector.onnx", {"output0": out}, input_shape=("batch", 1, 320, 384), metadata=meta
    )
    result = evaluate(images, labels, "voc", models_dir=models, progress=False)
    assert result["detector"] == "thermal"
    assert result["per_class"]["person"]["TP"] == 1 and result["FP"] == 1  # the same box again on f2


def test_cli_prints_one_json_object(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    images, labels = write_frames(tmp_path)
    argv = [
        "--images",
        str(images),
        "--labels",
        str(labels),
        "--format",
        "voc",
        "--detector",
        "obia",
        "--json",
        "--no-progress",
    ]
    assert eval_cli.main(argv) == 0
    result = json.loads(capsys.readouterr().out)
    assert {"CM", "CR", "Q", "mAP50", "per_class"} <= set(result)
    assert eval_cli.main([*argv[:-2], "--no-progress"]) == 0
    assert "person" in capsys.readouterr().out


def test_cli_pools_several_image_folders(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    first, first_labels = write_frames(tmp_path / "a")
    second, second_labels = write_frames(tmp_path / "b")
    argv = ["--format", "voc", "--detector", "obia", "--json", "--no-progress"]
    pairs = ["--images", str(first), "--labels", str(first_labels), "--images", str(second), "--labels"]
    assert eval_cli.main([*pairs, str(second_labels), *argv]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["images"] == 4 and (result["TP"], result["FP"], result["FN"]) == (4, 2, 2)
    with pytest.raises(ValueError, match="2 image folders but 3 label folders"):
        evaluate([first, second], [first_labels, second_labels, first_labels], "voc", "obia", progress=False)


def test_the_precision_recall_plot_is_a_png(tmp_path: Path) -> None:
    curves = {"person": (np.array([0.5, 1.0]), np.array([1.0, 0.5])), "vehicle": (np.array([0.2]), np.array([0.9]))}
    path = save_pr_plot(curves, {"person": 0.75, "vehicle": None}, tmp_path / "plots" / "m.png", "t")
    image = cv2.imread(str(path))
    assert image is not None and image.shape[0] > 300 and image.shape[1] > 300


def test_cli_evaluates_with_slicing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A 20 px person in a 4K frame: missed on the whole frame, found with ``--slice``."""
    images, labels = tmp_path / "images", tmp_path / "labels"
    images.mkdir()
    labels.mkdir()
    frame = np.zeros((2160, 3840, 3), np.uint8)
    frame[1000:1020, 2000:2020] = 255
    cv2.imwrite(str(images / "f.png"), frame)
    (labels / "f.txt").write_text(f"0 {2010 / 3840} {1010 / 2160} {20 / 3840} {20 / 2160}\n")
    (labels / "classes.txt").write_text("person\n")
    model = bright_spot_model(tmp_path / "spots.onnx")
    argv = ["--images", str(images), "--labels", str(labels), "--format", "yolo", "--detector", str(model)]
    assert eval_cli.main([*argv, "--json", "--no-progress"]) == 0
    whole = json.loads(capsys.readouterr().out)
    assert (whole["TP"], whole["FN"], whole["slicing"]) == (0, 1, None)
    assert eval_cli.main([*argv, "--slice", "640x640:64", "--json", "--no-progress"]) == 0
    sliced = json.loads(capsys.readouterr().out)
    assert (sliced["TP"], sliced["FP"], sliced["FN"]) == (1, 0, 0)
    assert sliced["slicing"]["tile"] == [640, 640] and sliced["slicing"]["overlap"] == 64
    assert eval_cli.main([*argv, "--slice", "640x640:64:nofull", "--no-progress"]) == 0
    assert "sliced 640x640:64:nofull" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        eval_cli.main([*argv, "--slice", "640x640:700"])
