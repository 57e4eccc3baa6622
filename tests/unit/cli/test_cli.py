"""The ``inus`` command line: argument checking and the tools it wires."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from services import cli
from tests.unit.geometry.test_geom_calibration import _render_views


def test_calibrate_writes_a_file_and_reports_the_reprojection_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    images = tmp_path / "boards"
    images.mkdir()
    _render_views(images, 8, seed=3)
    out = tmp_path / "cam.json"
    code = cli.main(["calibrate", "--images", str(images), "--board", "9x6", "--square", "0.025", "--out", str(out)])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert out.exists() and summary["images_used"] >= 4
    assert 0 < summary["rms_reprojection_px"] < 0.5


def test_calibrate_with_no_boards_fails_clearly(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["calibrate", "--images", str(tmp_path), "--out", str(tmp_path / "x.json")]) == 1
    assert "inus calibrate:" in capsys.readouterr().err


@pytest.mark.parametrize("board", ["9", "ax6", "1x6", "9x"])
def test_bad_board_sizes_are_refused(board: str) -> None:
    with pytest.raises(SystemExit):
        cli.build_parser().parse_args(["calibrate", "--images", ".", "--board", board])


def test_eval_tracking_prints_the_json_the_issue_names(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from evaluation.tracking import synthetic
    from evaluation.tracking.sequences import write_otb

    sequence = synthetic.single_target(n_frames=15)
    folder = write_otb(tmp_path / "seq", sequence.frames, sequence.boxes[1])
    code = cli.main(["eval", "tracking", "--sequence", str(folder), "--tracker", "KCF", "--json", "--no-progress"])
    assert code == 0
    row = json.loads(capsys.readouterr().out)["trackers"]["KCF"]
    assert set(row) == {"success_auc", "precision_20px", "fps"}
    assert row["success_auc"] > 0.5 and row["precision_20px"] > 0.8


def test_eval_detection_rejects_an_unknown_format(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        cli.main(["eval", "detection", "--images", ".", "--labels", ".", "--format", "kitti"])
    assert exit_.value.code == 2
    assert "invalid choice: 'kitti'" in capsys.readouterr().err


def test_eval_refuses_an_unknown_kind(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        cli.main(["eval", "quality"])
    assert "invalid choice: 'quality'" in capsys.readouterr().err
