"""Camera ego-motion between consecutive frames: a similarity transform from sparse optical flow + RANSAC."""

from __future__ import annotations

import logging
from collections.abc import Sequence

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from services.tracking.boxes import Box

logger = logging.getLogger(__name__)

IDENTITY = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


class EgoMotionConfig(BaseModel):
    """How the camera's own motion is estimated."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    enabled: bool = Field(default=True, title="Compensate camera motion before association")
    max_side: int = Field(default=320, ge=64, title="Longest side of the grey frames used (pixels)")
    max_corners: int = Field(default=300, ge=10, title="Most corners followed between frames")
    min_distance: float = Field(default=6.0, gt=0, title="Least distance between corners (small pixels)")
    ransac_threshold: float = Field(default=1.5, gt=0, title="RANSAC inlier distance (small pixels)")
    min_inliers: int = Field(default=12, ge=3, title="Fewest inliers for a transform to be trusted")


class EgoMotion:
    """Estimates, frame after frame, the transform taking the previous frame's pixels to the current one's."""

    def __init__(self, config: EgoMotionConfig | None = None) -> None:
        self.config = config or EgoMotionConfig()
        self._prev: np.ndarray | None = None
        self._prev_mask: np.ndarray | None = None
        self._scale = 1.0

    def estimate(self, image: np.ndarray, moving: Sequence[Box]) -> np.ndarray:
        """The 2 x 3 transform from the last frame given to ``image``; ``moving`` boxes are left out.

        The first frame, and any frame where too few corners agree, gives the identity.
        """
        grey, scale = self._small_grey(image)
        mask = np.full(grey.shape, 255, dtype=np.uint8)
        for x, y, w, h in moving:
            x0, y0 = max(0, int(x * scale)), max(0, int(y * scale))
            cv2.rectangle(mask, (x0, y0), (int((x + w) * scale) + 1, int((y + h) * scale) + 1), 0, -1)
        prev, prev_mask = self._prev, self._prev_mask
        same_size = prev is not None and prev.shape == grey.shape and abs(scale - self._scale) < 1e-9
        self._prev, self._prev_mask, self._scale = grey, mask, scale
        if not same_size or prev is None:
            return IDENTITY.copy()
        affine = self._between(prev, prev_mask, grey)
        if affine is None:
            return IDENTITY.copy()
        affine[:, 2] /= scale
        return affine

    def _small_grey(self, image: np.ndarray) -> tuple[np.ndarray, float]:
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
        scale = min(1.0, self.config.max_side / max(grey.shape[:2]))
        if scale < 1.0:
            grey = cv2.resize(grey, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        return grey, scale

    def _between(self, prev: np.ndarray, mask: np.ndarray | None, grey: np.ndarray) -> np.ndarray | None:
        cfg = self.config
        corners = cv2.goodFeaturesToTrack(
            prev, maxCorners=cfg.max_corners, qualityLevel=0.01, minDistance=cfg.min_distance, mask=mask
        )
        if corners is None or len(corners) < cfg.min_inliers:
            return None
        moved, status, _err = cv2.calcOpticalFlowPyrLK(prev, grey, corners, None)
        good = status.reshape(-1) == 1
        if int(good.sum()) < cfg.min_inliers:
            return None
        affine, inliers = cv2.estimateAffinePartial2D(
            corners[good], moved[good], method=cv2.RANSAC, ransacReprojThreshold=cfg.ransac_threshold
        )
        if affine is None or inliers is None or int(inliers.sum()) < cfg.min_inliers:
            return None
        return np.asarray(affine, dtype=np.float64)
