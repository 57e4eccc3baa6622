"""Onboard flight logs (ArduPilot DataFlash, PX4 ULog) to normalized samples: one assembly for both.

A log reader gives position fixes (boot time, UTC time, WGS84 position, velocity) and time series of the
platform attitude and of the gimbal, all on the autopilot's one boot clock. Each fix becomes a sample with
the attitude and gimbal nearest to it in time (within ``max_age_us``); a fix with none near is a sample
with that part unknown. Gimbal yaw relative to the vehicle heading is moved to the earth frame with the
paired platform yaw.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shared.contracts.common import AltitudeReference, AngleFrame
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.protocols.errors import Problem, note
from shared.protocols.rotations import level_pitch
from shared.protocols.sample import EPOCH, sample_id, validate_samples

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
MAX_AGE_US = 500_000
"""An attitude or gimbal sample farther than this from a fix is not paired with it."""
GPS_EPOCH_US = 315_964_800_000_000
"""1980-01-06 00:00:00 UTC, the start of GPS time, in microseconds since 1970."""
WEEK_US = 7 * 86_400 * 1_000_000
_LEAP_SECONDS = (  # GPS - UTC, from the UTC date it took effect (IERS bulletins)
    (datetime(2017, 1, 1, tzinfo=UTC), 18),
    (datetime(2015, 7, 1, tzinfo=UTC), 17),
    (datetime(2012, 7, 1, tzinfo=UTC), 16),
    (datetime(2009, 1, 1, tzinfo=UTC), 15),
    (datetime(2006, 1, 1, tzinfo=UTC), 14),
    (datetime(1999, 1, 1, tzinfo=UTC), 13),
)


def gps_to_utc_us(week: IntArray, ms_of_week: IntArray) -> IntArray:
    """UTC microseconds since 1970 of GPS week numbers and milliseconds of the week (leap seconds removed)."""
    gps_us = GPS_EPOCH_US + np.asarray(week, dtype=np.int64) * WEEK_US + np.asarray(ms_of_week, dtype=np.int64) * 1000
    leap = np.zeros_like(gps_us)
    for start, seconds in reversed(_LEAP_SECONDS):
        start_us = int((start - EPOCH).total_seconds()) * 1_000_000 + seconds * 1_000_000
        leap = np.where(gps_us >= start_us, seconds * 1_000_000, leap)
    return gps_us - leap


def nearest(times: IntArray, query: IntArray, max_age_us: int) -> IntArray:
    """Index into ``times`` of the time nearest each query time, -1 where none is within ``max_age_us``."""
    if times.size == 0:
        return np.full(len(query), -1, dtype=np.int64)
    order = np.argsort(times, kind="stable")
    ordered = times[order]
    right = np.clip(np.searchsorted(ordered, query), 0, ordered.size - 1)
    left = np.clip(right - 1, 0, ordered.size - 1)
    pick = np.where(np.abs(ordered[left] - query) <= np.abs(ordered[right] - query), left, right)
    return np.where(np.abs(ordered[pick] - query) <= max_age_us, order[pick], -1)


@dataclass(frozen=True)
class Angles:
    """Yaw (from north, or from the heading where ``yaw_relative``), pitch, roll (deg) on the boot clock (us)."""

    t_us: IntArray
    yaw: FloatArray
    pitch: FloatArray
    roll: FloatArray
    yaw_relative: NDArray[np.bool_] | None = None
    """Per sample: the yaw is relative to the vehicle heading (pitch and roll still from the horizon)."""

    def nearest(self, t_us: IntArray, max_age_us: int) -> IntArray:
        """Index of the sample nearest each time, -1 where none with finite angles is within ``max_age_us``."""
        index = nearest(self.t_us, t_us, max_age_us)
        if self.t_us.size == 0:
            return index
        safe = np.maximum(index, 0)
        finite = np.isfinite(self.yaw[safe]) & np.isfinite(self.pitch[safe]) & np.isfinite(self.roll[safe])
        return np.where(finite, index, -1)


@dataclass(frozen=True)
class Fixes:
    """Position fixes: boot time (us), UTC time (us since 1970), position (alt MSL), velocity NED (NaN: none)."""

    boot_us: IntArray
    utc_us: IntArray
    lat: FloatArray
    lon: FloatArray
    alt_m: FloatArray
    vn: FloatArray
    ve: FloatArray
    vd: FloatArray
    alt_ref: AltitudeReference = AltitudeReference.MSL


def utc_offset_us(boot_us: IntArray, utc_us: IntArray) -> int | None:
    """Boot clock to UTC: the largest (UTC - boot) over GPS messages, which is the least delayed one."""
    if len(boot_us) == 0:
        return None
    return int(np.max(np.asarray(utc_us, dtype=np.int64) - np.asarray(boot_us, dtype=np.int64)))


def assemble(
    asset: str,
    source: TelemetrySource,
    fmt: str,
    fixes: Fixes,
    attitude: Angles | None,
    gimbal: Angles | None,
    *,
    max_age_us: int = MAX_AGE_US,
) -> tuple[list[Telemetry], list[Problem]]:
    """One sample per fix, with the nearest attitude and gimbal angles."""
    problems: list[Problem] = []
    n = len(fixes.boot_us)
    att_i = attitude.nearest(fixes.boot_us, max_age_us) if attitude is not None else np.full(n, -1)
    gim_i = gimbal.nearest(fixes.boot_us, max_age_us) if gimbal is not None else np.full(n, -1)
    platforms = _platforms(attitude, att_i)
    gimbals = _gimbals(gimbal, gim_i, platforms)
    columns = zip(
        fixes.utc_us.tolist(),
        fixes.lat.tolist(),
        fixes.lon.tolist(),
        fixes.alt_m.tolist(),
        fixes.vn.tolist(),
        fixes.ve.tolist(),
        fixes.vd.tolist(),
        platforms,
        gimbals,
        strict=True,
    )
    rows: list[dict[str, Any]] = []
    for k, (utc, lat, lon, alt, vn, ve, vd, platform, gimbal_angles) in enumerate(columns):
        try:
            sample_time = EPOCH + timedelta(microseconds=utc)
        except OverflowError:
            problems.append(Problem(f"fix {k}: time out of range", fmt=fmt))
            continue
        row: dict[str, Any] = {
            "id": sample_id(asset, source, sample_time),
            "asset": asset,
            "sample_time": sample_time,
            "source": source,
            "position": {"lat": lat, "lon": lon, "alt_m": alt, "alt_ref": fixes.alt_ref},
            "platform": platform,
            "gimbal": gimbal_angles,
        }
        if math.isfinite(vn) and math.isfinite(ve) and math.isfinite(vd):
            row["velocity"] = {"north": vn, "east": ve, "down": vd}
        rows.append(row)
    samples, refused = validate_samples(rows, [(None, None)] * len(rows), fmt)
    unknown = int(np.count_nonzero(att_i < 0))
    if unknown:
        problems.append(
            note(f"{unknown} positions without an attitude within {max_age_us / 1e6:g} s; attitude unknown", fmt=fmt)
        )
    return samples, problems + refused


Angles3 = dict[str, float]
"""Yaw, pitch, roll fields of a contract attitude."""


def _platforms(attitude: Angles | None, index: IntArray) -> list[Angles3 | None]:
    """The platform attitude fields paired with each fix (None where none is near)."""
    if attitude is None:
        return [None] * len(index)
    yaw, pitch, roll = attitude.yaw.tolist(), attitude.pitch.tolist(), attitude.roll.tolist()
    out: list[Angles3 | None] = []
    for i in index.tolist():
        if i < 0:
            out.append(None)
            continue
        y, p, r = level_pitch(yaw[i], pitch[i], roll[i])
        out.append({"yaw_deg": y % 360.0, "pitch_deg": p, "roll_deg": r})
    return out


def _gimbals(gimbal: Angles | None, index: IntArray, platforms: list[Angles3 | None]) -> list[dict[str, Any] | None]:
    """Earth-frame gimbal fields paired with each fix; a heading-relative yaw needs the paired platform yaw."""
    if gimbal is None:
        return [None] * len(index)
    yaw, pitch, roll = gimbal.yaw.tolist(), gimbal.pitch.tolist(), gimbal.roll.tolist()
    relative = gimbal.yaw_relative.tolist() if gimbal.yaw_relative is not None else [False] * len(yaw)
    out: list[dict[str, Any] | None] = []
    for i, platform in zip(index.tolist(), platforms, strict=True):
        if i < 0 or (relative[i] and platform is None):
            out.append(None)
            continue
        g_yaw = yaw[i] + (platform["yaw_deg"] if relative[i] and platform is not None else 0.0)
        y, p, r = level_pitch(g_yaw, pitch[i], roll[i])
        out.append({"yaw_deg": y % 360.0, "pitch_deg": p, "roll_deg": r, "frame": AngleFrame.EARTH})
    return out
