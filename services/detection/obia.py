"""The OBIA thermal rule: hot pixels above a grey threshold, grouped by dilation, kept by area, classed by size.

Defaults are the INUS paper's parameters (grey threshold 170, dilation 20 px, objects of 10 to 30,000 px).
Interpretation (the paper gives only the numbers):

1. hot = grey > ``threshold`` (strictly above, on the 8-bit frame; colour frames are converted to grey);
2. the hot mask is dilated with an elliptical structuring element ``dilation_px`` pixels across (so fragments
   up to about ``dilation_px`` apart join, and holes close); its 8-connected components are the objects;
3. an object's area is the number of its hot pixels; objects outside [``min_area``, ``max_area``] are dropped;
4. the box is the bounding box of the object's hot pixels (``box_of="region"`` uses the dilated region);
5. class: ``vehicle`` when the box area is at least ``vehicle_min_box_area`` px², else ``person`` (675 px²
   separates HIT-UAV train persons from cars best at its 640x512 frames and 60-130 m altitudes);
6. score: how far the object's mean hot grey lies above the threshold, (mean - threshold) / (255 - threshold).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Literal

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy import ndimage

from services.detection.classes import PERSON, VEHICLE
from services.detection.detector import RawDetection, to_grey

logger = logging.getLogger(__name__)

MIN_SCORE = 0.01


class ObiaConfig(BaseModel):
    """Parameters of the OBIA rule."""

    model_config = ConfigDict(extra="forbid")

    threshold: int = Field(default=170, ge=0, le=254, title="Grey level above which a pixel is hot")
    dilation_px: int = Field(default=20, ge=0, title="Diameter (px) of the elliptical dilation element; 0: none")
    min_area: int = Field(default=10, ge=1, title="Fewest hot pixels of an object")
    max_area: int = Field(default=30_000, ge=1, title="Most hot pixels of an object")
    box_of: Literal["hot", "region"] = Field(default="hot", title="Box around the hot pixels or the dilated region")
    vehicle_min_box_area: float = Field(default=675.0, ge=0, title="Box area (px²) from which an object is a vehicle")
    score_threshold: float = Field(default=0.0, ge=0.0, le=1.0, title="Minimum score")


class ObiaDetector:
    """The OBIA rule as a Detector."""

    classes: tuple[str, ...] = (PERSON, VEHICLE)

    def __init__(self, config: ObiaConfig | None = None, name: str = "obia") -> None:
        self.config = config or ObiaConfig()
        self.name = name
        self.score_threshold = self.config.score_threshold
        d = self.config.dilation_px
        self._kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (d, d)) if d > 1 else None

    def detect(self, image: np.ndarray) -> list[RawDetection]:
        """Objects of one frame."""
        cfg = self.config
        grey = to_grey(image)
        hot = (grey > cfg.threshold).astype(np.uint8)
        region = cv2.dilate(hot, self._kernel) if self._kernel is not None else hot
        count, labels = cv2.connectedComponents(region, connectivity=8)
        if count <= 1:
            return []
        hot_labels = np.where(hot > 0, labels, 0)
        areas = np.bincount(hot_labels.ravel(), minlength=count)
        sums = np.bincount(hot_labels.ravel(), weights=grey.ravel().astype(np.float64), minlength=count)
        slices = ndimage.find_objects(hot_labels if cfg.box_of == "hot" else labels, max_label=count - 1)
        out = []
        for index, box in enumerate(slices, start=1):
            area = int(areas[index])
            if box is None or area < cfg.min_area or area > cfg.max_area:
                continue
            ys, xs = box
            x1, y1, x2, y2 = float(xs.start), float(ys.start), float(xs.stop), float(ys.stop)
            score = max((sums[index] / area - cfg.threshold) / (255 - cfg.threshold), MIN_SCORE)
            if score < self.score_threshold:
                continue
            class_id = 1 if (x2 - x1) * (y2 - y1) >= cfg.vehicle_min_box_area else 0
            out.append(RawDetection(x1, y1, x2, y2, float(min(score, 1.0)), class_id, self.classes[class_id]))
        return out

    def detect_batch(self, images: Sequence[np.ndarray]) -> list[list[RawDetection]]:
        """Objects of each frame (one after another: the rule has nothing to batch)."""
        return [self.detect(image) for image in images]
