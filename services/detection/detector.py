"""The detector interface every backend implements, and the raw detection it returns."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import cv2
import numpy as np

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class RawDetection:
    """One detected object: a box in image pixels (x right, y down, x2/y2 exclusive edges), score, class."""

    x1: float
    y1: float
    x2: float
    y2: float
    score: float
    class_id: int
    label: str


@runtime_checkable
class Detector(Protocol):
    """Finds objects in an image (HxWx3 BGR uint8 or HxW grey uint8).

    ``score_threshold`` is the operating point: detections scoring below it are not returned. Evaluation
    lowers it to trace the precision-recall curve and puts it back.
    """

    name: str
    classes: tuple[str, ...]
    score_threshold: float

    def detect(self, image: np.ndarray) -> list[RawDetection]:
        """Detections in one image."""
        ...

    def detect_batch(self, images: Sequence[np.ndarray]) -> list[list[RawDetection]]:
        """Detections in each image, batched where the backend can."""
        ...


def check_image(image: np.ndarray) -> np.ndarray:
    """Return ``image`` if it is HxW or HxWx3 (HxWx1 is squeezed) uint8, else raise ValueError."""
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8:
        raise ValueError("image must be a uint8 numpy array")
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3):
        if image.shape[0] == 0 or image.shape[1] == 0:
            raise ValueError("image is empty")
        return image
    raise ValueError(f"image must be HxW grey or HxWx3 BGR, got shape {image.shape}")


def to_grey(image: np.ndarray) -> np.ndarray:
    """HxW grey version of a grey or BGR image."""
    image = check_image(image)
    return image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)


def to_bgr(image: np.ndarray) -> np.ndarray:
    """HxWx3 BGR version of a grey or BGR image."""
    image = check_image(image)
    return image if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)


def is_grey(image: np.ndarray, sample_step: int = 7, tolerance: int = 2) -> bool:
    """True for one-channel images and for three-channel images whose channels agree within ``tolerance``
    grey levels (JPEG rounding) on a grid of pixels."""
    image = check_image(image)
    if image.ndim == 2:
        return True
    probe = image[::sample_step, ::sample_step].astype(np.int16)
    spread = probe.max(axis=2) - probe.min(axis=2)
    return bool(spread.max() <= tolerance)
