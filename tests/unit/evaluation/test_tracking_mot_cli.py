"""``inus eval mot``: the detector's corner boxes reach the tracker as x, y, w, h, and the scores show it."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from evaluation.tracking.sequences import write_mot
from services import cli


def _sequence(folder: Path, frames: int = 24) -> None:
    """A hot 30 x 24 px square crossing a cold grey frame, 4 px a frame, with its MOT ground truth."""
    (folder / "img1").mkdir(parents=True)
    rows = []
    for t in range(frames):
        image = np.full((240, 320), 40, np.uint8)
        x, y = 20 + 4 * t, 100
        image[y : y + 24, x : x + 30] = 230
        cv2.imwrite(str(folder / "img1" / f"{t + 1:06d}.png"), image)
        rows.append((t + 1, 1, x, y, 30, 24))
    write_mot(folder / "gt" / "gt.txt", np.array(rows, np.float64))


def test_mot_evaluation_with_a_real_detector_matches_its_boxes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _sequence(tmp_path / "crossing")
    argv = ["eval", "mot", "--sequence", str(tmp_path / "crossing"), "--detector", "obia", "--json", "--no-progress"]
    assert cli.main(argv) == 0
    scores = json.loads(capsys.readouterr().out)["crossing"]
    assert scores["gt_boxes"] == 24 and scores["id_switches"] == 0
    assert scores["precision"] > 0.9 and scores["mota"] > 0.8 and scores["motp_iou"] > 0.8
