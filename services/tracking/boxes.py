"""Axis-aligned image boxes (x, y, w, h in pixels): overlap, distance, validation and frame checks."""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

logger = logging.getLogger(__name__)

Box = tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class ScoredBox:
    """A detector's box with its class label and score."""

    box: Box
    label: str
    score: float


class InvalidBox(ValueError):
    """A box that cannot be tracked; the message says why."""


def as_box(values: Sequence[float]) -> Box:
    """Turn four numbers into a float box."""
    x, y, w, h = (float(v) for v in values)
    return (x, y, w, h)


def center(box: Box) -> tuple[float, float]:
    """The centre point of a box."""
    return (box[0] + box[2] / 2.0, box[1] + box[3] / 2.0)


def iou(a: Box, b: Box) -> float:
    """Intersection over union of two boxes (0 when either is empty)."""
    ix = max(0.0, min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0.0


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise IoU of boxes ``a`` (N, 4) and ``b`` (M, 4) in x, y, w, h form."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)))
    ax2, ay2 = a[:, 0] + a[:, 2], a[:, 1] + a[:, 3]
    bx2, by2 = b[:, 0] + b[:, 2], b[:, 1] + b[:, 3]
    iw = np.clip(np.minimum(ax2[:, None], bx2[None]) - np.maximum(a[:, 0, None], b[None, :, 0]), 0, None)
    ih = np.clip(np.minimum(ay2[:, None], by2[None]) - np.maximum(a[:, 1, None], b[None, :, 1]), 0, None)
    inter = iw * ih
    union = (a[:, 2] * a[:, 3])[:, None] + (b[:, 2] * b[:, 3])[None] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(union > 0, inter / union, 0.0)
    return np.nan_to_num(out, nan=0.0)


def center_distance(a: Box, b: Box) -> float:
    """Euclidean distance between two box centres, in pixels."""
    (ax, ay), (bx, by) = center(a), center(b)
    return math.hypot(ax - bx, ay - by)


def inside_fraction(box: Box, width: int, height: int) -> float:
    """Fraction of the box's area that lies inside a ``width`` x ``height`` frame."""
    area = box[2] * box[3]
    if area <= 0:
        return 0.0
    ix = max(0.0, min(box[0] + box[2], width) - max(box[0], 0.0))
    iy = max(0.0, min(box[1] + box[3], height) - max(box[1], 0.0))
    return ix * iy / area


def validate_box(values: Sequence[float], width: int, height: int, min_size: float, tolerance: float) -> Box:
    """Check a box drawn on a ``width`` x ``height`` frame and return it clipped to the frame.

    Raises :class:`InvalidBox` when a value is not finite, the box is empty, negative or smaller than
    ``min_size`` pixels on a side, or reaches more than ``tolerance`` pixels outside the frame.
    """
    if len(values) != 4:
        raise InvalidBox(f"a box has 4 values (x, y, w, h), got {len(values)}")
    try:
        x, y, w, h = as_box(values)
    except (TypeError, ValueError) as exc:
        raise InvalidBox(f"box values must be numbers: {exc}") from exc
    if not all(math.isfinite(v) for v in (x, y, w, h)):
        raise InvalidBox(f"box {values!r} has a value that is not a finite number")
    if w < 0 or h < 0:
        raise InvalidBox(f"box has a negative size ({w:g} x {h:g})")
    if w == 0 or h == 0:
        raise InvalidBox(f"box is empty ({w:g} x {h:g})")
    if w < min_size or h < min_size:
        raise InvalidBox(f"box {w:g} x {h:g} is smaller than {min_size:g} pixels on a side")
    if x < -tolerance or y < -tolerance or x + w > width + tolerance or y + h > height + tolerance:
        raise InvalidBox(f"box ({x:g}, {y:g}, {w:g}, {h:g}) reaches outside the {width} x {height} frame")
    x0, y0 = max(0.0, x), max(0.0, y)
    x1, y1 = min(float(width), x + w), min(float(height), y + h)
    return (x0, y0, x1 - x0, y1 - y0)
