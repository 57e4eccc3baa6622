"""One USV's LiDAR scan as the fusion receives it: the wire header and the (N, 3|4) float32 points."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from shared.contracts.usv import LidarScanHeader

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class View:
    """A scan: header (asset, capture time, reported pose, sensor height) and sensor-frame points."""

    header: LidarScanHeader
    points: NDArray[np.float32]

    @property
    def usv(self) -> str:
        """The USV that took the scan."""
        return self.header.asset
