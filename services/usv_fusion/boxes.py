"""Oriented obstacle boxes: the minimum-area rectangle of a cluster in the horizontal plane, and its heights."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

logger = logging.getLogger(__name__)

ELONGATED = 1.3
"""A box whose length exceeds its width by this factor has a heading; a rounder one has none."""


@dataclass(frozen=True)
class Box:
    """An oriented box: centre (local frame, m), length >= width, height, heading of the long side (compass deg)."""

    centre: NDArray[np.float64]
    length: float
    width: float
    height: float
    heading_deg: float | None

    def corners_xy(self) -> NDArray[np.float64]:
        """(4, 2) corners of the box in the horizontal plane."""
        heading = 0.0 if self.heading_deg is None else self.heading_deg
        yaw = math.radians(90.0 - heading)
        axis = np.array([math.cos(yaw), math.sin(yaw)])
        side = np.array([-axis[1], axis[0]])
        half_l, half_w = self.length / 2, self.width / 2
        signs = ((1, 1), (1, -1), (-1, -1), (-1, 1))
        return np.array([self.centre[:2] + a * half_l * axis + b * half_w * side for a, b in signs])


def fit_box(xyz: NDArray[np.float64], water_m: float) -> Box:
    """The box of a cluster: minimum-area rectangle in the plane; from the water (or its lowest point) to its top.

    A cluster that reaches down to the sea filter's height is taken to float: its box starts at the water
    (z = 0), because what lies below that height was removed with the sea.
    """
    xy = np.ascontiguousarray(xyz[:, :2], dtype=np.float32)
    if len(xy) >= 3:
        (cx, cy), (w, h), angle = cv2.minAreaRect(xy)
    else:
        cx, cy = (float(v) for v in xy.mean(axis=0))
        d = xy[-1] - xy[0]
        w, h, angle = float(np.hypot(*d)), 0.0, math.degrees(math.atan2(float(d[1]), float(d[0])))
    if w >= h:
        length, width, axis_deg = float(w), float(h), float(angle)
    else:
        length, width, axis_deg = float(h), float(w), float(angle) + 90.0
    z_top = float(xyz[:, 2].max())
    z_low = float(xyz[:, 2].min())
    bottom = 0.0 if z_low <= water_m + 0.5 else z_low
    heading = (90.0 - axis_deg) % 180.0 if length > ELONGATED * max(width, 1e-3) else None
    centre = np.array([cx, cy, (z_top + bottom) / 2])
    return Box(
        centre=centre,
        length=max(length, 0.1),
        width=max(width, 0.1),
        height=max(z_top - bottom, 0.1),
        heading_deg=heading,
    )
