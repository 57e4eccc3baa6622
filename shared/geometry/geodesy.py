"""WGS84 geodetic, ECEF, local NED/ENU and UTM conversions through pyproj (vectorized).

Latitudes and longitudes are degrees, heights metres above the WGS84 ellipsoid (not above mean sea level).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pyproj
from numpy.typing import ArrayLike, NDArray

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_B = WGS84_A * (1.0 - WGS84_F)
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)

UTM_MIN_LAT = -80.0
UTM_MAX_LAT = 84.0


@lru_cache(maxsize=64)
def _transformer(src: str, dst: str) -> pyproj.Transformer:
    return pyproj.Transformer.from_crs(src, dst, always_xy=True)


def _arrays(*values: ArrayLike) -> list[FloatArray]:
    arrays = np.broadcast_arrays(*[np.asarray(v, dtype=np.float64) for v in values])
    return [np.ascontiguousarray(a).ravel() for a in arrays]


def _rows_times(rows: FloatArray, matrix: FloatArray) -> FloatArray:
    """rows (N, 3) @ matrix (3, 3) without BLAS, which is slow for this shape."""
    return np.einsum("nj,jk->nk", rows, matrix)


def geodetic_to_ecef(lat: ArrayLike, lon: ArrayLike, h: ArrayLike) -> FloatArray:
    """WGS84 (lat, lon, h) to ECEF (N, 3) metres."""
    la, lo, hh = _arrays(lat, lon, h)
    x, y, z = _transformer("EPSG:4979", "EPSG:4978").transform(lo, la, hh)
    return np.column_stack([x, y, z])


def ecef_to_geodetic(xyz: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """ECEF (N, 3) metres to WGS84 (lat, lon, h)."""
    p = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    lon, lat, h = _transformer("EPSG:4978", "EPSG:4979").transform(
        np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]), np.ascontiguousarray(p[:, 2])
    )
    return np.asarray(lat), np.asarray(lon), np.asarray(h)


def ned_to_ecef_matrix(lat: float, lon: float) -> FloatArray:
    """3x3 matrix whose columns are the north, east and down unit vectors at (lat, lon) in ECEF."""
    phi, lam = np.radians(lat), np.radians(lon)
    sp, cp, sl, cl = np.sin(phi), np.cos(phi), np.sin(lam), np.cos(lam)
    return np.array(
        [
            [-sp * cl, -sl, -cp * cl],
            [-sp * sl, cl, -cp * sl],
            [cp, 0.0, -sp],
        ]
    )


def enu_to_ecef_matrices(lat: ArrayLike, lon: ArrayLike) -> FloatArray:
    """(N, 3, 3) matrices whose columns are east, north and up at each (lat, lon) in ECEF."""
    la, lo = _arrays(lat, lon)
    phi, lam = np.radians(la), np.radians(lo)
    sp, cp, sl, cl = np.sin(phi), np.cos(phi), np.sin(lam), np.cos(lam)
    zero = np.zeros_like(sp)
    east = np.stack([-sl, cl, zero], axis=-1)
    north = np.stack([-sp * cl, -sp * sl, cp], axis=-1)
    up = np.stack([cp * cl, cp * sl, sp], axis=-1)
    return np.stack([east, north, up], axis=-1)


def enu_to_ecef_matrix(lat: float, lon: float) -> FloatArray:
    """3x3 matrix whose columns are the east, north and up unit vectors at (lat, lon) in ECEF."""
    ned = ned_to_ecef_matrix(lat, lon)
    return np.column_stack([ned[:, 1], ned[:, 0], -ned[:, 2]])


def up_vectors_ecef(lat: ArrayLike, lon: ArrayLike) -> FloatArray:
    """Ellipsoid normals (N, 3), pointing up, at each (lat, lon)."""
    la, lo = _arrays(lat, lon)
    phi, lam = np.radians(la), np.radians(lo)
    cp = np.cos(phi)
    return np.column_stack([cp * np.cos(lam), cp * np.sin(lam), np.sin(phi)])


@dataclass(frozen=True)
class LocalOrigin:
    """Origin of a local tangent frame (NED or ENU)."""

    lat: float
    lon: float
    h: float

    def ecef(self) -> FloatArray:
        """ECEF (3,) of the origin."""
        return geodetic_to_ecef(self.lat, self.lon, self.h)[0]


def geodetic_to_ned(lat: ArrayLike, lon: ArrayLike, h: ArrayLike, origin: LocalOrigin) -> FloatArray:
    """WGS84 points to local NED (N, 3) metres at ``origin``."""
    d = geodetic_to_ecef(lat, lon, h) - origin.ecef()
    return _rows_times(d, ned_to_ecef_matrix(origin.lat, origin.lon))


def ned_to_geodetic(ned: ArrayLike, origin: LocalOrigin) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Local NED (N, 3) metres at ``origin`` to WGS84 (lat, lon, h)."""
    n = np.asarray(ned, dtype=np.float64).reshape(-1, 3)
    return ecef_to_geodetic(origin.ecef() + _rows_times(n, ned_to_ecef_matrix(origin.lat, origin.lon).T))


def geodetic_to_enu(lat: ArrayLike, lon: ArrayLike, h: ArrayLike, origin: LocalOrigin) -> FloatArray:
    """WGS84 points to local ENU (N, 3) metres at ``origin``."""
    d = geodetic_to_ecef(lat, lon, h) - origin.ecef()
    return _rows_times(d, enu_to_ecef_matrix(origin.lat, origin.lon))


def enu_to_geodetic(enu: ArrayLike, origin: LocalOrigin) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Local ENU (N, 3) metres at ``origin`` to WGS84 (lat, lon, h)."""
    e = np.asarray(enu, dtype=np.float64).reshape(-1, 3)
    return ecef_to_geodetic(origin.ecef() + _rows_times(e, enu_to_ecef_matrix(origin.lat, origin.lon).T))


@dataclass(frozen=True)
class UtmZone:
    """A UTM zone: number 1..60 and hemisphere."""

    number: int
    north: bool

    def __post_init__(self) -> None:
        if not 1 <= self.number <= 60:
            raise ValueError("UTM zone number must be in 1..60")

    @property
    def epsg(self) -> int:
        """EPSG code of WGS 84 / UTM in this zone (326xx north, 327xx south)."""
        return (32600 if self.north else 32700) + self.number

    @property
    def central_meridian_deg(self) -> float:
        """Longitude of the zone's central meridian."""
        return -183.0 + 6.0 * self.number

    @property
    def name(self) -> str:
        """Zone label like ``32N``."""
        return f"{self.number}{'N' if self.north else 'S'}"


def utm_zone_numbers(lat: ArrayLike, lon: ArrayLike, exceptions: bool = True) -> NDArray[np.int64]:
    """UTM zone number per point; ``exceptions`` applies the Norway (32V) and Svalbard (31X-37X) zones.

    Raises ValueError outside UTM's latitude range [-80, 84].
    """
    la, lo = _arrays(lat, lon)
    if np.any(~np.isfinite(la)) or np.any(~np.isfinite(lo)):
        raise ValueError("coordinates must be finite")
    if np.any(la < UTM_MIN_LAT) or np.any(la > UTM_MAX_LAT):
        raise ValueError("UTM is defined for latitudes in [-80, 84]; use a polar projection beyond")
    lo = (lo + 180.0) % 360.0 - 180.0
    zone = np.floor((lo + 180.0) / 6.0).astype(np.int64) + 1
    zone = np.clip(zone, 1, 60)
    if exceptions:
        norway = (la >= 56.0) & (la < 64.0) & (lo >= 3.0) & (lo < 12.0)
        zone = np.where(norway, 32, zone)
        svalbard = (la >= 72.0) & (lo >= 0.0) & (lo < 42.0)
        sv_zone = np.select([lo < 9.0, lo < 21.0, lo < 33.0], [31, 33, 35], default=37)
        zone = np.where(svalbard, sv_zone, zone)
    return zone


def utm_zone(lat: float, lon: float, exceptions: bool = True) -> UtmZone:
    """The UTM zone containing one point."""
    return UtmZone(int(utm_zone_numbers(lat, lon, exceptions)[0]), bool(lat >= 0.0))


@dataclass(frozen=True)
class UtmCoordinates:
    """Per-point UTM coordinates with each point's zone number and hemisphere."""

    easting: FloatArray
    northing: FloatArray
    zone_number: NDArray[np.int64]
    north: NDArray[np.bool_]


def to_utm(lat: ArrayLike, lon: ArrayLike, zone: UtmZone | None = None, exceptions: bool = True) -> UtmCoordinates:
    """WGS84 to UTM.

    With ``zone`` every point is projected in that one zone (e.g. a track that crosses a zone edge, so that
    differences stay metric); without it each point goes to its own zone (grouped, vectorized per zone).
    """
    la, lo = _arrays(lat, lon)
    e = np.empty_like(la)
    n = np.empty_like(la)
    if zone is not None:
        numbers = np.full(la.shape, zone.number, dtype=np.int64)
        north = np.full(la.shape, zone.north, dtype=bool)
    else:
        numbers = utm_zone_numbers(la, lo, exceptions)
        north = la >= 0.0
    keys = numbers * 2 + north.astype(np.int64)
    for key in np.unique(keys):
        sel = keys == key
        t = _transformer("EPSG:4326", f"EPSG:{UtmZone(int(key) // 2, bool(key % 2)).epsg}")
        e[sel], n[sel] = t.transform(lo[sel], la[sel])
    return UtmCoordinates(easting=e, northing=n, zone_number=numbers, north=north)


def from_utm(easting: ArrayLike, northing: ArrayLike, zone: UtmZone) -> tuple[FloatArray, FloatArray]:
    """UTM in ``zone`` to WGS84 (lat, lon)."""
    e, n = _arrays(easting, northing)
    lon, lat = _transformer(f"EPSG:{zone.epsg}", "EPSG:4326").transform(e, n)
    return np.asarray(lat), np.asarray(lon)


def grid_convergence_deg(lat: ArrayLike, lon: ArrayLike, zone: UtmZone | None = None) -> FloatArray:
    """Meridian convergence gamma (deg) at each point in ``zone`` (default: the first point's zone).

    Sign: true azimuth = grid azimuth + gamma (gamma > 0 east of the central meridian in the north).
    """
    la, lo = _arrays(lat, lon)
    z = zone if zone is not None else utm_zone(float(la[0]), float(lo[0]))
    factors = pyproj.Proj(f"EPSG:{z.epsg}").get_factors(lo, la)
    return np.asarray(factors.meridian_convergence, dtype=np.float64)


def grid_to_true_azimuth(
    grid_azimuth_deg: ArrayLike, lat: ArrayLike, lon: ArrayLike, zone: UtmZone | None = None
) -> FloatArray:
    """Grid azimuth (from UTM grid north) to true azimuth (from true north), degrees in [0, 360)."""
    g = np.atleast_1d(np.asarray(grid_azimuth_deg, dtype=np.float64)).ravel()
    return (g + grid_convergence_deg(lat, lon, zone)) % 360.0
