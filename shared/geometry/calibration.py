"""Chessboard calibration of the interior orientation with OpenCV, written as a validated calibration file."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from shared.geometry.camera import CalibrationFile, Intrinsics, save_calibration

logger = logging.getLogger(__name__)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
MIN_IMAGES = 4
SUBPIX_WINDOW = (11, 11)
SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 60, 1e-4)
CALIB_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 200, 1e-12)


class CalibrationError(RuntimeError):
    """The images do not allow a calibration (too few boards found, mixed sizes...)."""


@dataclass(frozen=True)
class CalibrationReport:
    """Outcome of :func:`run_calibration`."""

    intrinsics: Intrinsics
    rms_reprojection_px: float
    per_image_rms_px: dict[str, float]
    """RMS reprojection error of each used image (file name -> px)."""
    rejected: dict[str, str]
    """Images not used (file name -> why)."""
    output: Path


def board_object_points(board: tuple[int, int], square_m: float) -> NDArray[np.float32]:
    """Inner-corner coordinates (cols * rows, 3) in the board plane, metres, in OpenCV's corner order."""
    cols, rows = board
    grid = np.zeros((cols * rows, 3), np.float32)
    grid[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square_m
    return grid


def find_board_corners(gray: NDArray[np.uint8], board: tuple[int, int]) -> NDArray[np.float32] | None:
    """Sub-pixel inner corners (cols * rows, 1, 2) of a chessboard with ``board`` = (cols, rows), or None."""
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(gray, board, flags=flags)
    if not found:
        return None
    refined = cv2.cornerSubPix(gray, corners, SUBPIX_WINDOW, (-1, -1), SUBPIX_CRITERIA)
    return np.asarray(refined, dtype=np.float32)


def run_calibration(images_dir: Path, board: tuple[int, int], square_m: float, out: Path) -> CalibrationReport:
    """Calibrate from every chessboard image in ``images_dir`` and write the calibration file ``out``.

    ``board`` is the number of inner corners (columns, rows), e.g. (9, 6); ``square_m`` the square size.
    The model is Brown-Conrady with k1, k2, k3, p1, p2. Raises CalibrationError with fewer than
    ``MIN_IMAGES`` usable images.
    """
    if not (len(board) == 2 and min(board) >= 2):
        raise ValueError("board needs at least 2 x 2 inner corners")
    if not (math.isfinite(square_m) and square_m > 0.0):
        raise ValueError("square size must be positive")
    paths = sorted(p for p in Path(images_dir).iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    objp = board_object_points(board, square_m)
    names: list[str] = []
    image_points: list[NDArray[np.float32]] = []
    rejected: dict[str, str] = {}
    size: tuple[int, int] | None = None
    for path in paths:
        gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if gray is None:
            rejected[path.name] = "unreadable"
            continue
        this_size = (gray.shape[1], gray.shape[0])
        if size is not None and this_size != size:
            rejected[path.name] = f"size {this_size} differs from {size}"
            continue
        corners = find_board_corners(np.asarray(gray, dtype=np.uint8), board)
        if corners is None:
            rejected[path.name] = "board not found"
            continue
        size = this_size
        names.append(path.name)
        image_points.append(corners)
    if size is None or len(names) < MIN_IMAGES:
        raise CalibrationError(f"{len(names)} usable images in {images_dir}; at least {MIN_IMAGES} needed")

    object_points = [objp] * len(names)
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(
        object_points, image_points, size, None, None, criteria=CALIB_CRITERIA
    )
    per_image: dict[str, float] = {}
    for name, pts, rvec, tvec in zip(names, image_points, rvecs, tvecs, strict=True):
        proj, _ = cv2.projectPoints(objp, rvec, tvec, K, dist)
        per_image[name] = float(np.sqrt(np.mean(np.sum((proj - pts) ** 2, axis=2))))
    intrinsics = Intrinsics.from_opencv(K, np.asarray(dist).ravel()[:5], size[0], size[1])
    save_calibration(
        Path(out),
        CalibrationFile.from_intrinsics(intrinsics, rms_reprojection_px=float(rms), images_used=len(names)),
    )
    logger.info("calibrated from %d images (%d rejected), RMS %.3f px", len(names), len(rejected), rms)
    return CalibrationReport(
        intrinsics=intrinsics,
        rms_reprojection_px=float(rms),
        per_image_rms_px=per_image,
        rejected=rejected,
        output=Path(out),
    )
