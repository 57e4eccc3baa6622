"""Chessboard calibration on boards rendered through the platform's own camera model."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from shared.geometry.calibration import CalibrationError, run_calibration
from shared.geometry.camera import Distortion, Intrinsics, load_calibration
from shared.geometry.rotation import euler_zyx_to_matrix

TRUE = Intrinsics(640, 480, 560.0, 561.5, 322.4, 236.9, Distortion(k1=-0.19, k2=0.05, p1=0.0007, p2=-0.0004))
BOARD = (9, 6)
SQUARE = 0.025
SUPERSAMPLE = 2


def _render_views(out_dir: Path, n_views: int, seed: int) -> None:
    """Render a (9 x 6 inner corners) chessboard at varied poses by ray casting every sub-pixel."""
    offsets = (np.arange(SUPERSAMPLE) + 0.5) / SUPERSAMPLE - 0.5
    u, v = np.meshgrid(np.arange(TRUE.width), np.arange(TRUE.height))
    shape = (TRUE.height, TRUE.width, SUPERSAMPLE, SUPERSAMPLE)
    su = np.broadcast_to(u[..., None, None] + offsets[None, None, None, :], shape).ravel()
    sv = np.broadcast_to(v[..., None, None] + offsets[None, None, :, None], shape).ravel()
    rays = TRUE.pixels_to_rays(np.column_stack([su, sv]))  # through the distortion model, once
    rng = np.random.default_rng(seed)
    cols, rows = BOARD[0] + 1, BOARD[1] + 1
    centre = np.array([cols * SQUARE / 2, rows * SQUARE / 2, 0.0])
    for k in range(n_views):
        r = euler_zyx_to_matrix(rng.uniform(-25, 25), rng.uniform(-35, 35), rng.uniform(-35, 35))
        t = np.array([rng.uniform(-0.08, 0.08), rng.uniform(-0.05, 0.05), rng.uniform(0.33, 0.5)])
        t = t - r @ centre  # board centre at t
        normal = r[:, 2]
        s = (normal @ t) / np.einsum("nj,j->n", rays, normal)
        local = np.einsum("nj,jk->nk", s[:, None] * rays - t, r)  # board coordinates of the hit
        x, y = local[:, 0] / SQUARE, local[:, 1] / SQUARE
        on_squares = (x >= 0) & (x < cols) & (y >= 0) & (y < rows)
        on_board = (x >= -1.0) & (x < cols + 1.0) & (y >= -1.0) & (y < rows + 1.0) & (s > 0)
        dark = on_squares & ((np.floor(x) + np.floor(y)) % 2 == 0)
        value = np.where(on_board, np.where(dark, 20.0, 235.0), 110.0)
        img = value.reshape(TRUE.height, TRUE.width, SUPERSAMPLE * SUPERSAMPLE).mean(axis=2)
        img = np.clip(img + rng.normal(0, 1.5, img.shape), 0, 255).astype(np.uint8)
        cv2.imwrite(str(out_dir / f"view_{k:02d}.png"), img)


@pytest.fixture(scope="module")
def board_images(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("boards")
    _render_views(d, n_views=10, seed=7)
    cv2.imwrite(str(d / "blank.png"), np.full((480, 640), 128, np.uint8))
    return d


def test_calibration_recovers_the_rendering_camera(board_images: Path, tmp_path: Path) -> None:
    out = tmp_path / "calib.json"
    report = run_calibration(board_images, BOARD, SQUARE, out)
    got = report.intrinsics
    assert abs(got.fx / TRUE.fx - 1.0) < 0.01 and abs(got.fy / TRUE.fy - 1.0) < 0.01
    assert abs(got.cx - TRUE.cx) < 3.0 and abs(got.cy - TRUE.cy) < 3.0
    assert abs(got.distortion.k1 - TRUE.distortion.k1) < 0.03
    assert report.rms_reprojection_px < 0.3
    assert "blank.png" in report.rejected and len(report.per_image_rms_px) >= 8
    # The recovered model maps the image like the true one: ray directions agree within a pixel's width.
    px = np.column_stack([np.linspace(20, 620, 50), np.linspace(20, 460, 50)])
    angle = np.arccos(np.clip(np.sum(got.pixels_to_rays(px) * TRUE.pixels_to_rays(px), axis=1), -1, 1))
    assert np.degrees(angle).max() < 0.2
    saved = load_calibration(out)
    assert saved.intrinsics() == got and saved.images_used == len(report.per_image_rms_px)


def test_too_few_boards_is_an_error(tmp_path: Path) -> None:
    cv2.imwrite(str(tmp_path / "blank.png"), np.full((480, 640), 128, np.uint8))
    with pytest.raises(CalibrationError):
        run_calibration(tmp_path, BOARD, SQUARE, tmp_path / "out.json")
    assert not (tmp_path / "out.json").exists()
