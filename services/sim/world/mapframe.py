"""The world's metric map frame: a transverse Mercator (scale 1) centred on the WGS84 origin.

x points east, y north, metres; the scale error stays below 1e-8 within a few kilometres, so distances and
speeds measured in the map frame are true ground distances and speeds.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
import pyproj
from numpy.typing import ArrayLike, NDArray

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class MapFrame:
    """Local map projection anchored at (lat0, lon0)."""

    lat0: float
    lon0: float
    _forward: pyproj.Transformer = field(init=False, repr=False, compare=False)
    _inverse: pyproj.Transformer = field(init=False, repr=False, compare=False)
    _proj: pyproj.Proj = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        crs = pyproj.CRS.from_proj4(self.proj4)
        object.__setattr__(self, "_forward", pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True))
        object.__setattr__(self, "_inverse", pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True))
        object.__setattr__(self, "_proj", pyproj.Proj(crs))

    @property
    def proj4(self) -> str:
        """PROJ definition of the map frame (usable by any GIS to read the exported rasters)."""
        return (
            f"+proj=tmerc +lat_0={self.lat0!r} +lon_0={self.lon0!r} +k=1 +x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs"
        )

    def to_geodetic(self, x: ArrayLike, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Map (x east, y north) metres to (lat, lon) degrees."""
        xa = np.asarray(x, dtype=np.float64)
        ya = np.asarray(y, dtype=np.float64)
        lon, lat = self._inverse.transform(xa, ya)
        return np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)

    def to_map(self, lat: ArrayLike, lon: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """(lat, lon) degrees to map (x east, y north) metres."""
        la = np.asarray(lat, dtype=np.float64)
        lo = np.asarray(lon, dtype=np.float64)
        x, y = self._forward.transform(lo, la)
        return np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)

    def convergence_deg(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """Meridian convergence at map points (deg): true azimuth = grid (map) azimuth + convergence."""
        lat, lon = self.to_geodetic(x, y)
        factors = self._proj.get_factors(np.atleast_1d(lon), np.atleast_1d(lat))
        return np.asarray(factors.meridian_convergence, dtype=np.float64).reshape(np.shape(lat))
