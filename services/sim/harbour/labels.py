"""Per-point labels (obstacle ids) and object kinds shared by the scene, the LiDAR and the ground truth."""

from __future__ import annotations

import logging
from enum import StrEnum

logger = logging.getLogger(__name__)

WATER = 0
"""Label of sea-clutter returns from the water surface."""
LAND = 1
"""Label of returns from the quay, the coastline, the pier and the buildings on land."""
USV_IDS = (2, 3)
"""Labels of the first and the second USV (own hull in its own scan, the partner in the other's)."""
FIRST_OBSTACLE_ID = 10
"""Obstacles (buoys, boats, vessels) are numbered from here, in scene order."""


class ObjectKind(StrEnum):
    """What a labelled body is (water and land have only their labels)."""

    USV = "usv"
    BUOY = "buoy"
    SMALL_BOAT = "small_boat"
    VESSEL = "vessel"
