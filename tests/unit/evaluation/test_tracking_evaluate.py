"""Evaluation: OTB success AUC and precision, MOTA / IDF1 / HOTA on hand-made cases, sequence files."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from evaluation.tracking import synthetic
from evaluation.tracking.evaluate import (
    THRESHOLDS,
    eval_mot,
    eval_mot_sequence,
    eval_sequences,
    precision,
    success_curve,
    track_detections,
)
from evaluation.tracking.hota import hota
from evaluation.tracking.sequences import (
    SequenceError,
    load_mot_sequence,
    load_otb,
    read_boxes,
    read_mot,
    write_mot,
    write_otb,
)

GT = np.array([[10.0 + t, 10.0, 10.0, 10.0] for t in range(10)])


def _track(frames: range, track_id: int, dx: float = 0.0, y: float = 10.0) -> np.ndarray:
    return np.array([[t, track_id, 10.0 + t + dx, y, 10.0, 10.0] for t in frames], dtype=np.float64)


def test_success_and_precision_of_a_perfect_tracker() -> None:
    curve = success_curve(GT, GT)
    assert len(THRESHOLDS) == 21
    assert curve[:-1] == pytest.approx(np.ones(20))
    assert curve[-1] == 0.0, "no IoU exceeds the threshold 1"
    assert curve.mean() == pytest.approx(20 / 21)
    assert precision(GT, GT) == 1.0


def test_success_and_precision_of_a_shifted_tracker() -> None:
    pred = GT + np.array([2.0, 0.0, 0.0, 0.0])  # IoU 80 / 120 = 2/3 in every frame, centre error 2 px
    assert success_curve(pred, GT).mean() == pytest.approx(14 / 21)
    assert precision(pred, GT) == 1.0
    far = GT + np.array([25.0, 0.0, 0.0, 0.0])
    assert precision(far, GT) == 0.0
    assert precision(far, GT, pixels=30) == 1.0


def test_missing_predictions_count_as_failures_and_absent_truth_is_skipped() -> None:
    pred = GT.copy()
    pred[5:] = np.nan
    assert success_curve(pred, GT)[0] == pytest.approx(0.5)
    assert precision(pred, GT) == pytest.approx(0.5)
    truth = GT.copy()
    truth[5:] = np.nan
    assert success_curve(pred, truth)[0] == 1.0


def test_groundtruth_files_with_commas_tabs_spaces_and_nan(tmp_path: Path) -> None:
    path = tmp_path / "groundtruth_rect.txt"
    path.write_text("1,2,3,4\n5\t6\t7\t8\n9 10 11 12\nNaN,NaN,NaN,NaN\n\n")
    boxes = read_boxes(path)
    assert boxes[:3].tolist() == [[1, 2, 3, 4], [5, 6, 7, 8], [9, 10, 11, 12]]
    assert np.isnan(boxes[3]).all()
    path.write_text("1,2,3\n")
    with pytest.raises(SequenceError, match="expected 4 values"):
        read_boxes(path)


def test_sequence_frames_in_img_or_in_the_folder(tmp_path: Path) -> None:
    seq = synthetic.single_target(n_frames=3)
    written = write_otb(tmp_path / "a", seq.frames, seq.boxes[1])
    assert len(load_otb(written).frames) == 3
    flat = tmp_path / "b"
    flat.mkdir()
    for i, frame in enumerate(seq.frames):
        cv2.imwrite(str(flat / f"{i:05d}.png"), frame)
    (flat / "groundtruth_rect.txt").write_text("1 1 5 5\n1 1 5 5\n")
    loaded = load_otb(flat)
    assert len(loaded.frames) == 2 and loaded.boxes.shape == (2, 4)
    with pytest.raises(SequenceError, match=r"groundtruth_rect\.txt"):
        load_otb(tmp_path)


def test_eval_sequences_reports_every_tracker_and_draws_the_success_plot(tmp_path: Path) -> None:
    seq = synthetic.single_target(n_frames=20)
    folder = write_otb(tmp_path / "synthetic_car", seq.frames, seq.boxes[1])
    plot = tmp_path / "success.png"
    result = eval_sequences([folder, folder], ["KCF", "mosse"], plot=plot, progress=False)
    assert set(result) == {"trackers"}
    assert set(result["trackers"]) == {"KCF", "MOSSE"}
    for figures in result["trackers"].values():
        assert set(figures) == {"success_auc", "precision_20px", "fps"}
        assert 0.6 < figures["success_auc"] <= round(20 / 21, 4)
        assert figures["precision_20px"] == 1.0
        assert figures["fps"] > 0
    image = cv2.imread(str(plot))
    assert image is not None and image.shape[0] > 200


def test_mot_metrics_of_a_perfect_tracker() -> None:
    gt = _track(range(1, 11), 1)
    result = eval_mot(gt, gt)
    assert result["mota"] == 1.0 and result["idf1"] == 1.0 and result["hota"] == pytest.approx(1.0)
    assert result["deta"] == pytest.approx(1.0) and result["assa"] == pytest.approx(1.0)


def test_mot_metrics_when_the_id_changes_halfway() -> None:
    gt = _track(range(1, 11), 1)
    pred = np.vstack([_track(range(1, 6), 7), _track(range(6, 11), 8)])
    result = eval_mot(gt, pred)
    assert result["id_switches"] == 1
    assert result["mota"] == pytest.approx(0.9)
    assert result["idf1"] == pytest.approx(0.5)
    assert result["deta"] == pytest.approx(1.0)
    assert result["assa"] == pytest.approx(0.5)
    assert result["hota"] == pytest.approx(math.sqrt(0.5))


def test_mot_metrics_when_half_the_frames_are_missed() -> None:
    gt = _track(range(1, 11), 1)
    result = eval_mot(gt, gt[:5])
    assert result["mota"] == pytest.approx(0.5)
    assert result["idf1"] == pytest.approx(2 * 5 / (2 * 5 + 5))
    assert result["hota"] == pytest.approx(0.5)


def test_mot_metrics_with_a_false_positive_track() -> None:
    gt = _track(range(1, 11), 1)
    pred = np.vstack([gt, _track(range(1, 3), 9, y=200.0)])
    result = eval_mot(gt, pred)
    assert result["false_positives"] == 2
    assert result["mota"] == pytest.approx(0.8)
    assert result["deta"] == pytest.approx(10 / 12)


def test_two_objects_whose_ids_swap_halfway() -> None:
    gt = np.vstack([_track(range(1, 11), 1), _track(range(1, 11), 2, y=100.0)])
    pred = np.vstack(
        [
            _track(range(1, 6), 1),
            _track(range(1, 6), 2, y=100.0),
            _track(range(6, 11), 2),
            _track(range(6, 11), 1, y=100.0),
        ]
    )
    result = eval_mot(gt, pred)
    assert result["id_switches"] == 2
    assert result["mota"] == pytest.approx(0.9)
    assert result["idf1"] == pytest.approx(0.5)
    assert result["assa"] == pytest.approx(1 / 3)
    assert result["hota"] == pytest.approx(math.sqrt(1 / 3))


def test_hota_averages_over_localisation_thresholds() -> None:
    gt = _track(range(1, 11), 1)
    shifted = _track(range(1, 11), 1, dx=2.0)  # IoU 2/3: a true positive for alpha 0.05 ... 0.65
    result = hota(gt, shifted)
    assert result["hota"] == pytest.approx(13 / 19)
    assert result["loca"] == pytest.approx(2 / 3)
    assert hota(gt, np.zeros((0, 6)))["hota"] == 0.0


def test_mot_files_round_trip_and_ignored_ground_truth_rows(tmp_path: Path) -> None:
    rows = _track(range(1, 4), 5)
    path = write_mot(tmp_path / "pred.txt", rows)
    assert read_mot(path) == pytest.approx(rows, abs=0.01)
    gt = tmp_path / "gt.txt"
    gt.write_text("1,1,10,10,10,10,1,1,1\n2,1,11,10,10,10,0,1,1\n")
    assert read_mot(gt, ground_truth=True).shape == (1, 6)
    assert read_mot(gt).shape == (2, 6)
    assert eval_mot(gt, path)["gt_boxes"] == 1


def test_tracking_noisy_detections_of_a_crossing_from_a_moving_uav_scores_well() -> None:
    seq = synthetic.crossing(n_frames=60, camera=synthetic.shaking_camera(amplitude=20.0))
    rng = np.random.default_rng(4)
    detections = [synthetic.simulated_detections(seq.truth(t), (320, 240), rng) for t in range(len(seq.frames))]
    result = eval_mot(seq.mot_rows(), track_detections(detections, seq.frames))
    assert result["id_switches"] == 0
    assert result["mota"] >= 0.9
    assert result["idf1"] >= 0.9
    assert result["hota"] >= 0.7


def test_mot_sequence_folder_is_detected_tracked_and_scored(tmp_path: Path) -> None:
    seq = synthetic.crossing(n_frames=30)
    folder = tmp_path / "walk"
    (folder / "frames").mkdir(parents=True)
    for t, frame in enumerate(seq.frames, start=1):
        cv2.imwrite(str(folder / "frames" / f"{t:06d}.jpg"), frame)
    write_mot(folder / "gt" / "gt.txt", seq.mot_rows())
    (folder / "seqinfo.ini").write_text("[Sequence]\nname=walk\nimDir=frames\nseqLength=30\n")
    loaded = load_mot_sequence(folder)
    assert len(loaded.frames) == 30 and len(loaded.truth) == len(seq.mot_rows())
    rng = np.random.default_rng(0)
    calls: list[int] = []

    def detect(t: int, image: np.ndarray) -> list:
        calls.append(t)
        assert image.shape == (240, 320, 3)
        return synthetic.simulated_detections(seq.truth(t), (320, 240), rng, false_alarms=0.0)

    result = eval_mot_sequence(folder, detect, progress=False)
    assert calls == list(range(30))
    assert result["mota"] > 0.85 and result["id_switches"] == 0
    with pytest.raises(SequenceError, match="gt/gt"):
        load_mot_sequence(tmp_path)
