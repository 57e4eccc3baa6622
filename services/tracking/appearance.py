"""Appearance of a boxed object as a hue-saturation histogram, and how alike two appearances are."""

from __future__ import annotations

import logging

import cv2
import numpy as np

from services.tracking.boxes import Box

logger = logging.getLogger(__name__)

BINS = (16, 16)
SHRINK = 0.1


def histogram(image: np.ndarray, box: Box) -> np.ndarray | None:
    """Normalised H-S histogram of the inner part of ``box`` (None when the box has no pixels in view)."""
    height, width = image.shape[:2]
    dx, dy = box[2] * SHRINK, box[3] * SHRINK
    x0, y0 = max(0, int(box[0] + dx)), max(0, int(box[1] + dy))
    x1, y1 = min(width, int(box[0] + box[2] - dx)), min(height, int(box[1] + box[3] - dy))
    if x1 - x0 < 2 or y1 - y0 < 2:
        return None
    hsv = cv2.cvtColor(image[y0:y1, x0:x1], cv2.COLOR_BGR2HSV)
    hist = cv2.calcHist([hsv], [0, 1], None, list(BINS), [0, 180, 0, 256])
    total = float(hist.sum())
    return hist / total if total > 0 else None


def similarity(a: np.ndarray | None, b: np.ndarray | None) -> float:
    """1 minus the Bhattacharyya distance of two histograms: 1 for the same colours, 0 for disjoint ones."""
    if a is None or b is None:
        return 0.0
    return 1.0 - float(cv2.compareHist(a, b, cv2.HISTCMP_BHATTACHARYYA))
