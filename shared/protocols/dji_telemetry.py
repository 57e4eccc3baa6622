"""DJI SRT records to normalized telemetry: which altitude, which time, which attitude, which velocity.

Altitude: the height above the take-off point (``rel_alt``, ``H``, ``BAROMETER``; reference "home")
is used when present, because DJI's "absolute" altitude changes meaning across models (barometric
sea-level estimate on most, ellipsoidal with RTK on some) and is often tens of metres off; with
``prefer_absolute`` (or when nothing else is there) ``abs_alt`` / ``altitude`` is taken as MSL. The third
``GPS(...)`` value is the last resort (MSL), reported as a note.

Attitude: the aircraft's (``F.PRY``, ``drone_*``) relative to true north and the horizon; gimbal angles
(``G.PRY``, ``gb_*``) are earth-referenced too (yaw from true north, pitch from the horizon). A cue without
the aircraft's attitude gives a sample whose platform attitude is unknown (None), never a made-up one.

Velocity: DJI writes speeds, not a velocity: ``H.S`` (over ground) along the course over ground, which is
taken from the positions of the neighbouring cues, and ``V.S`` (climb positive) as down = -V.S.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta, timezone
from typing import Any

from shared.contracts.common import AltitudeReference, AngleFrame
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.protocols.dji_srt import SrtRecord
from shared.protocols.errors import Problem, note
from shared.protocols.rotations import level_pitch
from shared.protocols.sample import EPOCH, sample_id, validate_samples

logger = logging.getLogger(__name__)

M_PER_DEG = 111_320.0
COURSE_MIN_MOVE_M = 2.0
"""The course over ground is taken over neighbouring cues at least this far apart..."""
COURSE_MAX_SPAN_S = 6.0
"""...and at most this long apart; otherwise it is unknown."""
STILL_M_S = 0.05
"""A horizontal speed below this is no motion: the course does not matter."""


@dataclass(slots=True)
class _Cue:
    """A cue with a position and a time, before it becomes a sample."""

    record: SrtRecord
    time: datetime
    alt_m: float
    alt_ref: AltitudeReference

    @property
    def lat(self) -> float:
        assert self.record.lat is not None
        return self.record.lat

    @property
    def lon(self) -> float:
        assert self.record.lon is not None
        return self.record.lon


def _altitude(record: SrtRecord, prefer_absolute: bool) -> tuple[float, AltitudeReference, bool] | None:
    candidates = [(record.rel_alt_m, AltitudeReference.HOME), (record.abs_alt_m, AltitudeReference.MSL)]
    if prefer_absolute:
        candidates.reverse()
    for value, ref in candidates:
        if value is not None:
            return value, ref, False
    if record.gps_alt_m is not None:
        return record.gps_alt_m, AltitudeReference.MSL, True
    return None


def _time_anchor(records: list[SrtRecord], zone: timezone) -> datetime | None:
    for record in records:
        if record.clock is not None and record.start_s is not None:
            return record.clock.replace(tzinfo=zone) - timedelta(seconds=record.start_s)
    return None


def srt_video_start(
    records: list[SrtRecord], *, utc_offset: timedelta = timedelta(0), start_time: datetime | None = None
) -> datetime | None:
    """The UTC time of the video's first frame (cue time 0): ``start_time``, else a timed cue's clock moved
    back by its start; None for files without both (cues without timing lines, or without a clock)."""
    anchor = start_time if start_time is not None else _time_anchor(records, timezone(utc_offset))
    return anchor.astimezone(UTC) if anchor is not None else None


def srt_to_telemetry(
    records: list[SrtRecord],
    asset: str,
    *,
    utc_offset: timedelta = timedelta(0),
    start_time: datetime | None = None,
    prefer_absolute: bool = False,
) -> tuple[list[Telemetry], list[Problem]]:
    """Samples from parsed cues, and the problems of cues that give none.

    Time: the cue's clock line (drone local time, read at ``utc_offset`` from UTC), else the cue
    start added to ``start_time`` or to the clock of another cue; with neither, counted from 1970.
    """
    zone = timezone(utc_offset)
    anchor = start_time if start_time is not None else _time_anchor(records, zone)
    problems: list[Problem] = []
    if anchor is None and not any(r.clock for r in records) and records:
        problems.append(note("no clock time in the file; times count from 1970-01-01 (give a start time)", fmt="srt"))
        anchor = EPOCH
    cues: list[_Cue] = []
    last_time: datetime | None = None
    for record in records:
        cue = _cue(record, zone, anchor, prefer_absolute, problems)
        if cue is None:
            continue
        if last_time is not None and cue.time < last_time:
            problems.append(note("time goes backwards", line=record.line, fmt="srt"))
        last_time = cue.time
        cues.append(cue)
    velocities = _velocities(cues)
    rows = [_row(cue, v, asset) for cue, v in zip(cues, velocities, strict=True)]
    samples, refused = validate_samples(rows, [(None, cue.record.line) for cue in cues], "srt")
    _summarise(cues, velocities, problems)
    return samples, problems + refused


def _summarise(cues: list[_Cue], velocities: list[Velocity | None], problems: list[Problem]) -> None:
    unknown = [c for c in cues if c.record.drone_ypr is None]
    if unknown:
        problems.append(
            note(
                f"{len(unknown)} cues carry no aircraft attitude; attitude unknown",
                line=unknown[0].record.line,
                fmt="srt",
            )
        )
    no_course = [c for c, v in zip(cues, velocities, strict=True) if v is None and c.record.h_speed_m_s is not None]
    if no_course:
        problems.append(
            note(
                f"{len(no_course)} cues move too little between their neighbours for a course over ground; "
                "velocity unknown",
                line=no_course[0].record.line,
                fmt="srt",
            )
        )


def _cue(
    record: SrtRecord, zone: timezone, anchor: datetime | None, prefer_absolute: bool, problems: list[Problem]
) -> _Cue | None:
    def problem(message: str) -> None:
        problems.append(note(message, line=record.line, fmt="srt"))

    if record.lat is None or record.lon is None:
        problem("cue without a position")
        return None
    if record.lat == 0.0 and record.lon == 0.0:
        problem("cue without a GPS fix (0, 0)")
        return None
    altitude = _altitude(record, prefer_absolute)
    if altitude is None:
        problem("cue without an altitude")
        return None
    alt_m, alt_ref, from_gps = altitude
    if from_gps:
        problem("altitude taken from the third GPS() value, whose meaning varies by firmware")
    try:
        if record.clock is not None:
            sample_time = record.clock.replace(tzinfo=zone).astimezone(UTC)
        elif anchor is not None and record.start_s is not None:
            sample_time = (anchor + timedelta(seconds=record.start_s)).astimezone(UTC)
        else:
            problem("cue without a usable time")
            return None
    except OverflowError:
        problem("cue time out of range")
        return None
    return _Cue(record, sample_time, alt_m, alt_ref)


def _course(cues: list[_Cue], i: int) -> float | None:
    """Course over ground (rad from north) at cue ``i``, from the nearest neighbours far enough apart."""
    n = len(cues)
    here = cues[i]
    for m in range(1, n):
        a, b = cues[max(i - m, 0)], cues[min(i + m, n - 1)]
        if (b.time - a.time).total_seconds() > COURSE_MAX_SPAN_S or (i - m < 0 and i + m >= n):
            return None
        dn = (b.lat - a.lat) * M_PER_DEG
        de = (b.lon - a.lon) * M_PER_DEG * math.cos(math.radians(here.lat))
        if math.hypot(dn, de) >= COURSE_MIN_MOVE_M:
            return math.atan2(de, dn)
    return None


Velocity = tuple[float, float, float]
"""North, east, down (m/s)."""


def _velocities(cues: list[_Cue]) -> list[Velocity | None]:
    out: list[Velocity | None] = []
    for i, cue in enumerate(cues):
        hs, vs = cue.record.h_speed_m_s, cue.record.v_speed_m_s
        if hs is None or vs is None:
            out.append(None)
            continue
        course = 0.0 if abs(hs) < STILL_M_S else _course(cues, i)
        if course is None:
            out.append(None)
            continue
        out.append((hs * math.cos(course), hs * math.sin(course), -vs))
    return out


def _row(cue: _Cue, velocity: Velocity | None, asset: str) -> dict[str, Any]:
    """The sample's fields, for the contract to validate."""
    record = cue.record
    row: dict[str, Any] = {
        "id": sample_id(asset, TelemetrySource.SRT, cue.time),
        "asset": asset,
        "sample_time": cue.time,
        "source": TelemetrySource.SRT,
        "position": {"lat": cue.lat, "lon": cue.lon, "alt_m": cue.alt_m, "alt_ref": cue.alt_ref},
    }
    if record.gimbal_ypr is not None:
        yaw, pitch, roll = level_pitch(*record.gimbal_ypr)
        row["gimbal"] = {"yaw_deg": yaw % 360.0, "pitch_deg": pitch, "roll_deg": roll, "frame": AngleFrame.EARTH}
    if record.drone_ypr is not None:
        yaw, pitch, roll = level_pitch(*record.drone_ypr)
        row["platform"] = {"yaw_deg": yaw % 360.0, "pitch_deg": pitch, "roll_deg": roll}
    if record.zoom is not None:
        row["camera"] = {"zoom": record.zoom}
    if velocity is not None:
        row["velocity"] = {"north": velocity[0], "east": velocity[1], "down": velocity[2]}
    return row
