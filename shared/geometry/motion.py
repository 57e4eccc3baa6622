"""Speed and heading of tracks: the paper's one-second differencing and a constant-velocity Kalman filter.

Headings are degrees clockwise from true north in [0, 360); speeds m/s.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shared.geometry.geodesy import (
    LocalOrigin,
    UtmZone,
    enu_to_ecef_matrix,
    enu_to_geodetic,
    geodetic_to_enu,
    grid_convergence_deg,
    to_utm,
    utm_zone,
)

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class DifferencedMotion:
    """Speed and heading from pairs of fixes about one interval apart (one entry per pair)."""

    t_start: FloatArray
    t_end: FloatArray
    speed_mps: FloatArray
    grid_azimuth_deg: FloatArray
    """Azimuth from UTM grid north (the paper's arctan(dE / dN))."""
    heading_deg: FloatArray
    """Azimuth from true north: grid azimuth plus the meridian convergence at the pair's midpoint."""
    zone: UtmZone


def differenced_motion(
    t: ArrayLike,
    lat: ArrayLike,
    lon: ArrayLike,
    interval_s: float = 1.0,
    tolerance_s: float = 0.25,
    zone: UtmZone | None = None,
) -> DifferencedMotion:
    """Pair each fix with the later fix closest to ``interval_s`` after it and difference them in UTM.

    Every fix of the track is projected in one zone (default: the first fix's), so pairs that straddle a
    zone edge stay metric. Pairs whose time gap differs from ``interval_s`` by more than ``tolerance_s`` are
    skipped.
    """
    tt = np.asarray(t, dtype=np.float64).ravel()
    la = np.asarray(lat, dtype=np.float64).ravel()
    lo = np.asarray(lon, dtype=np.float64).ravel()
    if not (tt.size == la.size == lo.size) or tt.size == 0:
        raise ValueError("t, lat and lon must be non-empty and of equal length")
    if np.any(np.diff(tt) <= 0.0):
        raise ValueError("times must increase strictly")
    z = zone if zone is not None else utm_zone(float(la[0]), float(lo[0]))
    utm = to_utm(la, lo, zone=z)
    j = np.searchsorted(tt, tt + interval_s)
    cand = np.stack([np.clip(j - 1, 0, tt.size - 1), np.clip(j, 0, tt.size - 1)], axis=1)
    best = cand[np.arange(tt.size), np.argmin(np.abs(tt[cand] - (tt[:, None] + interval_s)), axis=1)]
    i = np.arange(tt.size)
    keep = (best > i) & (np.abs(tt[best] - tt - interval_s) <= tolerance_s)
    i, best = i[keep], best[keep]
    de = utm.easting[best] - utm.easting[i]
    dn = utm.northing[best] - utm.northing[i]
    dt = tt[best] - tt[i]
    grid_az = np.degrees(np.arctan2(de, dn)) % 360.0
    mid_lat = 0.5 * (la[i] + la[best])
    mid_lon = 0.5 * (lo[i] + lo[best])
    gamma = grid_convergence_deg(mid_lat, mid_lon, z) if i.size else np.zeros(0)
    return DifferencedMotion(
        t_start=tt[i],
        t_end=tt[best],
        speed_mps=np.hypot(de, dn) / dt,
        grid_azimuth_deg=grid_az,
        heading_deg=(grid_az + gamma) % 360.0,
        zone=z,
    )


@dataclass(frozen=True)
class MotionEstimate:
    """Filtered state of a track at time ``t``."""

    t: float
    lat: float
    lon: float
    speed_mps: float
    heading_deg: float
    speed_sigma_mps: float
    heading_sigma_deg: float
    """1-sigma heading error; 180 when the speed is too small for a heading to mean anything."""
    position_cov_en: FloatArray
    """(2, 2) filtered position covariance (m^2), east-north."""


class ConstantVelocityKalman:
    """Constant-velocity Kalman filter of one track in a local east-north tangent plane.

    The plane is tangent at the first fix; velocities are turned into the local east-north at the current
    position before the heading is read, so the heading is from true north there. Process noise is white
    acceleration of spectral density ``accel_psd`` (m^2/s^3) per axis.
    """

    def __init__(self, accel_psd: float = 1.0, initial_speed_sigma_mps: float = 15.0) -> None:
        if not (accel_psd > 0.0 and initial_speed_sigma_mps > 0.0):
            raise ValueError("accel_psd and initial_speed_sigma_mps must be positive")
        self.accel_psd = accel_psd
        self.initial_speed_sigma_mps = initial_speed_sigma_mps
        self._origin: LocalOrigin | None = None
        self._t = math.nan
        self._x = np.zeros(4)
        self._p = np.zeros((4, 4))

    @property
    def initialized(self) -> bool:
        """True once the first fix has been taken."""
        return self._origin is not None

    def update(self, t: float, lat: float, lon: float, cov_en: ArrayLike, h: float = 0.0) -> MotionEstimate:
        """Take one fix (east-north covariance in m^2, e.g. from the fix's error estimate) at time ``t``.

        Raises ValueError for a time before the last update.
        """
        r = np.asarray(cov_en, dtype=np.float64).reshape(2, 2)
        if not (np.all(np.isfinite(r)) and np.all(np.linalg.eigvalsh(0.5 * (r + r.T)) >= 0.0)):
            raise ValueError("fix covariance must be finite and positive semi-definite")
        if not all(math.isfinite(v) for v in (t, lat, lon, h)):
            raise ValueError("fix time and position must be finite")
        if self._origin is None:
            self._origin = LocalOrigin(lat, lon, h)
            self._t = t
            self._x = np.zeros(4)
            self._p = np.zeros((4, 4))
            self._p[:2, :2] = r
            self._p[2, 2] = self._p[3, 3] = self.initial_speed_sigma_mps**2
            return self.estimate()
        if t < self._t:
            raise ValueError(f"fix at t={t} is older than the track's last update t={self._t}")
        self.predict(t)
        z = geodetic_to_enu(lat, lon, h, self._origin)[0, :2]
        hm = np.zeros((2, 4))
        hm[0, 0] = hm[1, 1] = 1.0
        innovation = z - self._x[:2]
        s = self._p[:2, :2] + r
        k = self._p[:, :2] @ np.linalg.inv(s)
        self._x = self._x + k @ innovation
        ikh = np.eye(4) - k @ hm
        self._p = ikh @ self._p @ ikh.T + k @ r @ k.T  # Joseph form
        return self.estimate()

    def predict(self, t: float) -> None:
        """Propagate the state to time ``t`` (no fix)."""
        if self._origin is None:
            raise ValueError("no fix yet")
        dt = t - self._t
        if dt < 0.0:
            raise ValueError("cannot predict backwards")
        f = np.eye(4)
        f[0, 2] = f[1, 3] = dt
        q1 = self.accel_psd * np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]])
        q = np.zeros((4, 4))
        q[np.ix_([0, 2], [0, 2])] = q1
        q[np.ix_([1, 3], [1, 3])] = q1
        self._x = f @ self._x
        self._p = f @ self._p @ f.T + q
        self._t = t

    def estimate(self) -> MotionEstimate:
        """Current speed, heading and position with their uncertainty."""
        if self._origin is None:
            raise ValueError("no fix yet")
        lat, lon, _ = enu_to_geodetic([[self._x[0], self._x[1], 0.0]], self._origin)
        # Velocity from the origin's tangent plane into east-north at the current position.
        turn = enu_to_ecef_matrix(float(lat[0]), float(lon[0])).T @ enu_to_ecef_matrix(
            self._origin.lat, self._origin.lon
        )
        rot = turn[:2, :2]
        v = rot @ self._x[2:]
        pv = rot @ self._p[2:, 2:] @ rot.T
        speed = float(math.hypot(v[0], v[1]))
        heading = math.degrees(math.atan2(v[0], v[1])) % 360.0
        if speed > 1e-9:
            g = v / speed
            speed_sigma = math.sqrt(max(float(g @ pv @ g), 0.0))
            hg = np.array([v[1], -v[0]]) / speed**2
            heading_sigma = min(math.degrees(math.sqrt(max(float(hg @ pv @ hg), 0.0))), 180.0)
        else:
            speed_sigma = math.sqrt(max(float(np.trace(pv)) / 2.0, 0.0))
            heading_sigma = 180.0
        return MotionEstimate(
            t=self._t,
            lat=float(lat[0]),
            lon=float(lon[0]),
            speed_mps=speed,
            heading_deg=heading,
            speed_sigma_mps=speed_sigma,
            heading_sigma_deg=heading_sigma,
            position_cov_en=self._p[:2, :2].copy(),
        )
