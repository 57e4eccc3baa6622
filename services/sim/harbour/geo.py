"""Local east-north-up (ENU) frame at a WGS84 origin, and conversions to and from latitude/longitude/height."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pyproj import Transformer

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class EnuFrame:
    """A topocentric ENU frame on the WGS84 ellipsoid (exact, through ECEF, by PROJ)."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    _to_enu: Transformer = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        pipeline = (
            "+proj=pipeline +step +proj=cart +ellps=WGS84 "
            f"+step +proj=topocentric +ellps=WGS84 +lat_0={self.lat_deg!r} +lon_0={self.lon_deg!r} +h_0={self.alt_m!r}"
        )
        object.__setattr__(self, "_to_enu", Transformer.from_pipeline(pipeline))

    def to_wgs84(self, enu: ArrayLike) -> NDArray[np.float64]:
        """ENU metres (..., 3) to (..., 3) latitude deg, longitude deg, ellipsoidal height m."""
        pts = np.asarray(enu, dtype=np.float64)
        flat = pts.reshape(-1, 3)
        lon, lat, alt = self._to_enu.transform(flat[:, 0], flat[:, 1], flat[:, 2], direction="INVERSE")
        return np.stack([lat, lon, alt], axis=-1).reshape(pts.shape)

    def to_enu(self, lla: ArrayLike) -> NDArray[np.float64]:
        """(..., 3) latitude deg, longitude deg, ellipsoidal height m to ENU metres."""
        pts = np.asarray(lla, dtype=np.float64)
        flat = pts.reshape(-1, 3)
        e, n, u = self._to_enu.transform(flat[:, 1], flat[:, 0], flat[:, 2])
        return np.stack([e, n, u], axis=-1).reshape(pts.shape)
