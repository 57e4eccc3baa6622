"""Closed smooth paths (loops) and periodic motions along them: s(t), speed(t), pure functions of t.

A loop is a closed polyline resampled at a uniform arc-length step; a motion is a speed profile planned
along it (cruise speed, limits on acceleration, braking and lateral acceleration in turns, stops with a dwell
time) integrated once into a table of (t, s) nodes covering one period.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from services.sim.world.mapframe import FloatArray

logger = logging.getLogger(__name__)


def _resample_closed(points: FloatArray, step: float) -> FloatArray:
    closed = np.vstack([points, points[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(8, round(cum[-1] / step))
    s = np.linspace(0.0, cum[-1], n, endpoint=False)
    return np.column_stack([np.interp(s, cum, closed[:, 0]), np.interp(s, cum, closed[:, 1])])


def fillet_polygon(vertices: ArrayLike, radius: float, step: float = 0.5) -> FloatArray:
    """Closed polygon with every corner replaced by a circular arc of ``radius`` (smaller where needed)."""
    v = np.asarray(vertices, dtype=np.float64)
    m = len(v)
    out: list[FloatArray] = []
    for i in range(m):
        a, p, b = v[i - 1], v[i], v[(i + 1) % m]
        d1 = p - a
        d2 = b - p
        l1, l2 = float(np.linalg.norm(d1)), float(np.linalg.norm(d2))
        u1, u2 = d1 / l1, d2 / l2
        turn = math.atan2(u1[0] * u2[1] - u1[1] * u2[0], float(u1 @ u2))
        if abs(turn) < 1e-6:
            out.append(p[None, :])
            continue
        r = min(radius, 0.45 * min(l1, l2) / math.tan(abs(turn) / 2))
        t = r * math.tan(abs(turn) / 2)
        left = np.array([-u1[1], u1[0]]) * math.copysign(1.0, turn)
        centre = p - u1 * t + left * r
        start = math.atan2(*(p - u1 * t - centre)[::-1])
        n = max(2, math.ceil(abs(turn) * r / step) + 1)
        ang = start + np.linspace(0.0, turn, n)
        out.append(centre + r * np.column_stack([np.cos(ang), np.sin(ang)]))
    return np.vstack(out)


@dataclass(frozen=True)
class Loop:
    """A closed path in the map frame, sampled every ``ds`` metres."""

    points: FloatArray
    """(K, 2) map points; the segment from the last point leads back to the first."""
    ds: float
    _tangents: FloatArray = field(init=False, repr=False, compare=False)
    _segments: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        d = np.roll(self.points, -1, axis=0) - np.roll(self.points, 1, axis=0)
        object.__setattr__(self, "_tangents", d / np.linalg.norm(d, axis=1)[:, None])
        seg = np.roll(self.points, -1, axis=0) - self.points
        object.__setattr__(self, "_segments", seg / np.linalg.norm(seg, axis=1)[:, None])

    @classmethod
    def from_points(cls, points: ArrayLike, step: float = 0.5) -> Loop:
        """Resample a closed dense polyline at a uniform step close to ``step``."""
        p = _resample_closed(np.asarray(points, dtype=np.float64), step)
        closed = np.vstack([p, p[:1]])
        length = float(np.linalg.norm(np.diff(closed, axis=0), axis=1).sum())
        return cls(points=p, ds=length / len(p))

    @property
    def length(self) -> float:
        """Total length (m)."""
        return self.ds * len(self.points)

    def tangents(self) -> FloatArray:
        """(K, 2) unit tangents (central differences)."""
        return self._tangents

    def curvature(self, smooth_m: float = 2.0) -> FloatArray:
        """(K,) signed curvature (1/m, positive turning left), smoothed over about ``smooth_m``."""
        seg = np.roll(self.points, -1, axis=0) - self.points
        ang = np.arctan2(seg[:, 1], seg[:, 0])
        dang = (ang - np.roll(ang, 1) + np.pi) % (2 * np.pi) - np.pi
        kappa = dang / self.ds
        w = max(1, round(smooth_m / self.ds))
        kernel = np.ones(2 * w + 1) / (2 * w + 1)
        padded = np.concatenate([kappa[-w:], kappa, kappa[:w]])
        return np.convolve(padded, kernel, mode="valid")

    def at(self, s: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Points (N, 2) at arc lengths ``s`` (wrapping around the loop) and the unit direction of travel there.

        The direction is that of the polyline segment holding the point, so it is exactly the derivative of
        the position along the loop.
        """
        k = len(self.points)
        f = np.mod(np.atleast_1d(np.asarray(s, dtype=np.float64)), self.length) / self.ds
        i = np.minimum(np.floor(f).astype(np.int64), k - 1)
        t = (f - i)[:, None]
        j = (i + 1) % k
        p = self.points[i] * (1.0 - t) + self.points[j] * t
        return p, self._segments[i]

    def offset(self, distance: float) -> Loop:
        """The parallel loop ``distance`` metres to the right of the direction of travel."""
        tan = self.tangents()
        right = np.column_stack([tan[:, 1], -tan[:, 0]])
        return Loop.from_points(self.points + distance * right, self.ds)

    def reversed(self) -> Loop:
        """The same loop travelled the other way."""
        return Loop(points=self.points[::-1].copy(), ds=self.ds)

    def distance_to(self, xy: ArrayLike) -> FloatArray:
        """Distance (m) from each point (N, 2) to the nearest loop sample."""
        q = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        d2 = ((q[:, None, :] - self.points[None, ::2, :]) ** 2).sum(axis=2)
        return np.sqrt(d2.min(axis=1))


@dataclass(frozen=True)
class Stop:
    """A place on a loop where the mover comes to rest for ``dwell_s`` seconds."""

    s: float
    dwell_s: float


@dataclass(frozen=True)
class Motion:
    """Periodic motion along a loop: s(t + period) = s(t) + length."""

    times: FloatArray
    """Node times, from 0 to ``period``, non-decreasing."""
    arcs: FloatArray
    """Arc length at each node, from 0 to ``length``."""
    length: float

    @property
    def period(self) -> float:
        """Time to travel the loop once, stops included (s)."""
        return float(self.times[-1])

    def s_at(self, t: ArrayLike) -> FloatArray:
        """Arc length (unwrapped) at times ``t``."""
        ta = np.asarray(t, dtype=np.float64)
        laps = np.floor(ta / self.period)
        tau = ta - laps * self.period
        return np.interp(tau, self.times, self.arcs) + laps * self.length

    def speed_at(self, t: ArrayLike) -> FloatArray:
        """Speed (m/s) at times ``t``: the slope of s(t) on the node segment holding t."""
        ta = np.asarray(t, dtype=np.float64)
        tau = ta - np.floor(ta / self.period) * self.period
        i = np.clip(np.searchsorted(self.times, tau, side="right") - 1, 0, len(self.times) - 2)
        dt = self.times[i + 1] - self.times[i]
        ds = self.arcs[i + 1] - self.arcs[i]
        return np.where(dt > 0, ds / np.where(dt > 0, dt, 1.0), 0.0)


def plan_motion(
    loop: Loop,
    cruise_mps: float,
    accel_mps2: float,
    brake_mps2: float,
    lateral_mps2: float,
    stops: tuple[Stop, ...] = (),
) -> Motion:
    """Fastest profile under the cruise speed, turn and acceleration limits, halting at each stop."""
    k = len(loop.points)
    ds = loop.ds
    kappa = np.abs(loop.curvature())
    v = np.minimum(cruise_mps, np.sqrt(lateral_mps2 / np.maximum(kappa, 1e-9)))
    stop_idx = {round(st.s / ds) % k: st.dwell_s for st in stops}
    for idx in stop_idx:
        v[idx] = 0.0
    two_a, two_b = 2.0 * accel_mps2 * ds, 2.0 * brake_mps2 * ds
    vl = v.tolist()
    for n in range(2 * k):
        i, prev = n % k, (n - 1) % k
        vl[i] = min(vl[i], math.sqrt(vl[prev] ** 2 + two_a))
    for n in range(2 * k, 0, -1):
        i, nxt = n % k, (n + 1) % k
        vl[i] = min(vl[i], math.sqrt(vl[nxt] ** 2 + two_b))
    v = np.array(vl + vl[:1])
    dt = 2.0 * ds / np.maximum(v[:-1] + v[1:], 1e-9)
    times: list[float] = [0.0]
    arcs: list[float] = [0.0]
    t = 0.0
    for i in range(k):
        if i in stop_idx:
            t += stop_idx[i]
            times.append(t)
            arcs.append(i * ds)
        t += float(dt[i])
        times.append(t)
        arcs.append((i + 1) * ds)
    return Motion(times=np.array(times), arcs=np.array(arcs), length=loop.length)
