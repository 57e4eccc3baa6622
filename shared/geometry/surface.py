"""Ground surfaces a ray can be intersected with: a constant ellipsoidal height, home altitude, a height grid."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

NPZ_HEIGHT_REFERENCE = "wgs84_ellipsoid"


@dataclass(frozen=True)
class EllipsoidHeight:
    """Flat ground in the paper's sense: a constant height (m) above the WGS84 ellipsoid."""

    h_m: float

    def __post_init__(self) -> None:
        if not math.isfinite(self.h_m):
            raise ValueError("height must be finite")

    @property
    def height(self) -> float:
        """The surface's ellipsoidal height (m)."""
        return self.h_m

    def shifted(self, dh_m: float) -> EllipsoidHeight:
        """The same surface raised by ``dh_m``."""
        return EllipsoidHeight(self.h_m + dh_m)


@dataclass(frozen=True)
class HomeAltitude:
    """Ground at the take-off point's ellipsoidal height plus an offset (m), e.g. for a sloping field."""

    home_h_ellipsoid_m: float
    offset_m: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.home_h_ellipsoid_m) and math.isfinite(self.offset_m)):
            raise ValueError("heights must be finite")

    @property
    def height(self) -> float:
        """The surface's ellipsoidal height (m)."""
        return self.home_h_ellipsoid_m + self.offset_m

    def shifted(self, dh_m: float) -> HomeAltitude:
        """The same surface raised by ``dh_m``."""
        return replace(self, offset_m=self.offset_m + dh_m)


@dataclass(frozen=True)
class HeightGrid:
    """A DEM: ellipsoidal heights (m) on a regular latitude/longitude grid, interpolated bilinearly.

    ``heights[i, j]`` is the height at (lat0 + i * dlat, lon0 + j * dlon): node registration, so the grid
    covers [lat0, lat0 + (rows - 1) dlat] x [lon0, lon0 + (cols - 1) dlon]. ``dlat`` may be negative
    (north-up rasters). NaN cells are holes: rays landing there are refused.
    """

    heights: FloatArray
    lat0: float
    lon0: float
    dlat: float
    dlon: float

    def __post_init__(self) -> None:
        h = np.array(self.heights, dtype=np.float64, copy=True)  # own, read-only copy
        if h.ndim != 2 or h.shape[0] < 2 or h.shape[1] < 2:
            raise ValueError("heights must be a 2-D grid of at least 2 x 2")
        if not np.any(np.isfinite(h)):
            raise ValueError("height grid has no valid cell")
        if self.dlat == 0.0 or self.dlon <= 0.0 or not (math.isfinite(self.dlat) and math.isfinite(self.dlon)):
            raise ValueError("dlat must be non-zero and dlon positive")
        h.setflags(write=False)
        object.__setattr__(self, "heights", h)

    @classmethod
    def from_gdal_geotransform(cls, heights: ArrayLike, geotransform: tuple[float, ...]) -> HeightGrid:
        """From a raster read elsewhere: GDAL geotransform (lon_origin, dlon, 0, lat_origin, 0, dlat).

        The geotransform gives the outer corner of pixel (0, 0) (pixel-is-area); the grid's nodes are the
        pixel centres.
        """
        x0, dx, rx, y0, ry, dy = (float(v) for v in geotransform)
        if rx != 0.0 or ry != 0.0:
            raise ValueError("rotated geotransforms are not supported")
        return cls(np.asarray(heights, dtype=np.float64), y0 + dy / 2.0, x0 + dx / 2.0, dy, dx)

    @classmethod
    def load_npz(cls, path: Path) -> HeightGrid:
        """Read the documented ``.npz`` layout (see :meth:`save_npz`)."""
        with np.load(Path(path), allow_pickle=False) as data:
            ref = str(data["height_reference"])
            if ref != NPZ_HEIGHT_REFERENCE:
                raise ValueError(f"height grid must hold {NPZ_HEIGHT_REFERENCE} heights, not {ref!r}")
            return cls(
                np.asarray(data["heights"], dtype=np.float64),
                float(data["lat0"]),
                float(data["lon0"]),
                float(data["dlat"]),
                float(data["dlon"]),
            )

    def save_npz(self, path: Path) -> None:
        """Write keys heights (rows, cols), lat0, lon0, dlat, dlon (deg) and height_reference."""
        np.savez_compressed(
            Path(path),
            heights=self.heights,
            lat0=self.lat0,
            lon0=self.lon0,
            dlat=self.dlat,
            dlon=self.dlon,
            height_reference=NPZ_HEIGHT_REFERENCE,
        )

    @property
    def min_height(self) -> float:
        """Lowest valid height (m)."""
        return float(np.nanmin(self.heights))

    @property
    def max_height(self) -> float:
        """Highest valid height (m)."""
        return float(np.nanmax(self.heights))

    @property
    def cell_size_m(self) -> float:
        """Approximate smallest node spacing (m) at the grid's centre."""
        lat_c = self.lat0 + 0.5 * (self.heights.shape[0] - 1) * self.dlat
        m_per_deg = 111_320.0
        return min(abs(self.dlat) * m_per_deg, self.dlon * m_per_deg * max(math.cos(math.radians(lat_c)), 1e-6))

    def height_at(self, lat: ArrayLike, lon: ArrayLike) -> FloatArray:
        """Bilinear height at each point; NaN outside the grid or next to a hole."""
        la = np.asarray(lat, dtype=np.float64).ravel()
        lo = np.asarray(lon, dtype=np.float64).ravel()
        rows, cols = self.heights.shape
        fi = (la - self.lat0) / self.dlat
        fj = (lo - self.lon0) / self.dlon
        with np.errstate(invalid="ignore"):
            inside = (fi >= 0.0) & (fi <= rows - 1) & (fj >= 0.0) & (fj <= cols - 1)
        fi = np.where(inside, fi, 0.0)
        fj = np.where(inside, fj, 0.0)
        i0 = np.minimum(np.floor(fi).astype(np.int64), rows - 2)
        j0 = np.minimum(np.floor(fj).astype(np.int64), cols - 2)
        ti = fi - i0
        tj = fj - j0
        h = self.heights
        out = (
            h[i0, j0] * (1.0 - ti) * (1.0 - tj)
            + h[i0 + 1, j0] * ti * (1.0 - tj)
            + h[i0, j0 + 1] * (1.0 - ti) * tj
            + h[i0 + 1, j0 + 1] * ti * tj
        )
        out[~inside] = np.nan
        return out

    def shifted(self, dh_m: float) -> HeightGrid:
        """The same grid raised by ``dh_m``."""
        return replace(self, heights=self.heights + dh_m)


Surface = EllipsoidHeight | HomeAltitude | HeightGrid
