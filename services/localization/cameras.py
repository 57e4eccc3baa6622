"""Interior orientation of the camera that took a frame: calibration file, configured lens, or reported FOV.

Order (the first that applies wins; nothing is guessed):

1. the calibration named by the frame (``FrameRef.calibration``), read from ``calibrations_dir/<id>.json``;
   a named calibration that is not there is refused, never replaced by another;
2. the camera's configured calibration file;
3. without a calibration, a pinhole from the field of view the pose reports (``pose.camera.hfov_deg``), else
   from the camera's configured nominal ``hfov_deg`` times the reported zoom.

A calibration holds at its ``calibration_zoom``; a frame's reported zoom scales its focal lengths (or, with
only a field of view reported, the zoom that gives that field of view). A calibration of another image size
with the same aspect ratio is rescaled to the frame (analysis frames are often downscaled).
"""

from __future__ import annotations

import logging
import re
import threading
from dataclasses import replace
from pathlib import Path

from scipy.optimize import brentq

from services.localization.config import LocalizationSettings
from shared.contracts.frames import FrameRef
from shared.geometry.camera import Intrinsics, load_calibration

logger = logging.getLogger(__name__)

_CALIBRATION_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,127}$")
ASPECT_TOLERANCE = 0.01
"""Largest relative aspect-ratio difference between a calibration and a frame that is rescaled, not refused."""


class UnknownCamera(ValueError):
    """No interior orientation can be had for a frame without guessing."""


def scaled_to(intrinsics: Intrinsics, width: int, height: int) -> Intrinsics:
    """The same lens on an image resized to ``width`` x ``height`` (pixel centres at integers)."""
    if (width, height) == (intrinsics.width, intrinsics.height):
        return intrinsics
    sx, sy = width / intrinsics.width, height / intrinsics.height
    if abs(sx / sy - 1.0) > ASPECT_TOLERANCE:
        raise UnknownCamera(
            f"calibration is for {intrinsics.width}x{intrinsics.height}, the frame is {width}x{height} "
            "(another aspect ratio: cropped, not resized)"
        )
    return replace(
        intrinsics,
        width=width,
        height=height,
        fx=intrinsics.fx * sx,
        fy=intrinsics.fy * sy,
        cx=(intrinsics.cx + 0.5) * sx - 0.5,
        cy=(intrinsics.cy + 0.5) * sy - 0.5,
    )


def zoom_for_hfov(intrinsics: Intrinsics, hfov_deg: float) -> float:
    """The zoom factor that turns ``intrinsics`` into a lens of horizontal field of view ``hfov_deg``."""
    return float(brentq(lambda k: intrinsics.zoomed(k).hfov_deg - hfov_deg, 1e-3, 1e3, xtol=1e-12))


class CameraModels:
    """Resolves (and caches the files of) each frame's interior orientation."""

    def __init__(self, settings: LocalizationSettings) -> None:
        self.settings = settings
        self._files: dict[Path, Intrinsics] = {}
        self._lock = threading.Lock()

    def intrinsics(self, frame: FrameRef) -> Intrinsics:
        """The frame's interior orientation; raises :class:`UnknownCamera` when it cannot be had."""
        camera = self.settings.camera(frame.asset, frame.camera)
        state = frame.pose.camera if frame.pose is not None else None
        zoom = state.zoom if state is not None else None
        hfov = state.hfov_deg if state is not None else None
        base = self._calibration(frame)
        if base is not None:
            base = scaled_to(base, frame.width, frame.height)
            if zoom is not None:
                return base.zoomed(zoom / camera.calibration_zoom)
            if hfov is not None:
                return base.zoomed(zoom_for_hfov(base, hfov))
            return base
        if hfov is not None:
            return Intrinsics.from_hfov(frame.width, frame.height, hfov)
        if camera.hfov_deg is not None:
            return Intrinsics.from_hfov(frame.width, frame.height, camera.hfov_deg).zoomed(zoom or 1.0)
        raise UnknownCamera(
            f"no interior orientation for {frame.asset}/{frame.camera}: no calibration, no reported field of view "
            "and no configured hfov_deg"
        )

    def _calibration(self, frame: FrameRef) -> Intrinsics | None:
        if frame.calibration is not None:
            return self._named(frame.calibration)
        path = self.settings.camera(frame.asset, frame.camera).calibration_file
        return None if path is None else self._load(path)

    def _named(self, calibration: str) -> Intrinsics:
        folder = self.settings.calibrations_dir
        if not _CALIBRATION_ID.match(calibration):
            raise UnknownCamera(f"calibration id {calibration!r} is not a plain file name")
        if folder is None:
            raise UnknownCamera(f"frame names calibration {calibration!r} but no calibrations_dir is configured")
        path = folder / f"{calibration}.json"
        if not path.is_file():
            raise UnknownCamera(f"calibration {calibration!r} not found in {folder}")
        return self._load(path)

    def _load(self, path: Path) -> Intrinsics:
        with self._lock:
            found = self._files.get(path)
        if found is not None:
            return found
        try:
            found = load_calibration(path).intrinsics()
        except (OSError, ValueError) as exc:  # pydantic's ValidationError is a ValueError
            raise UnknownCamera(f"calibration file {path} cannot be used: {exc}") from exc
        with self._lock:
            self._files[path] = found
        logger.info("loaded calibration %s (%dx%d, fx %.1f)", path, found.width, found.height, found.fx)
        return found
