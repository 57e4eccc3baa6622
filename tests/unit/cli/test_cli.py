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
