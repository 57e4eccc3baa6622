"""DJI SRT records to normalized telemetry: which altitude, which time, which frames.

Altitude: the height above the take-off point (``rel_alt``, ``H``, ``BAROMETER``; reference "home")
is used when present, because DJI's "absolute" altitude changes meaning across models (barometric
sea-level estimate on most, ellipsoidal with RTK on some) and is often tens of metres off; with
``prefer_absolute`` (or when nothing else is there) ``abs_alt`` / ``altitude`` is taken as MSL. The third
``GPS(...)`` value is the last resort (MSL), reported as a problem. Gimbal ``gb_*`` angles are relative to
true north and the horizon (earth frame). Most variants carry no platform attitude: it is then reported
level, heading taken from the gimbal yaw when there is one (0 otherwise), and a problem says so.
"""

from __future__ import annotations

import logging
from datetime import UTC, datetime, timedelta, timezone

from pydantic import ValidationError

from shared.contracts.common import (
    AltitudeReference,
    AngleFrame,
    Attitude,
    CameraState,
    GeoPosition,
    GimbalAttitude,
)
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.protocols.dji_srt import SrtRecord
from shared.protocols.errors import Problem
from shared.protocols.rotations import level_pitch
from shared.protocols.sample import EPOCH, sample_id, validation_detail

logger = logging.getLogger(__name__)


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
        problems.append(
            Problem("no clock time in the file; times count from 1970-01-01 (give a start time)", fmt="srt")
        )
        anchor = EPOCH
    samples: list[Telemetry] = []
    last_time: datetime | None = None
    for record in records:
        sample = _sample(record, asset, zone, anchor, prefer_absolute, problems)
        if sample is None:
            continue
        if last_time is not None and sample.sample_time < last_time:
            problems.append(Problem("time goes backwards", line=record.line, fmt="srt"))
        last_time = sample.sample_time
        samples.append(sample)
    levelled = [r for r in records if r.drone_ypr is None]
    if samples and levelled:
        problems.append(
            Problem(
                f"{len(levelled)} cues carry no platform attitude; reported level (heading from the gimbal yaw)",
                line=levelled[0].line,
                fmt="srt",
            )
        )
    return samples, problems


def _sample(
    record: SrtRecord,
    asset: str,
    zone: timezone,
    anchor: datetime | None,
    prefer_absolute: bool,
    problems: list[Problem],
) -> Telemetry | None:
    def problem(message: str) -> None:
        problems.append(Problem(message, line=record.line, fmt="srt"))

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
    try:
        gimbal = None
        if record.gimbal_ypr is not None:
            g_yaw, g_pitch, g_roll = level_pitch(*record.gimbal_ypr)
            gimbal = GimbalAttitude(yaw_deg=g_yaw % 360.0, pitch_deg=g_pitch, roll_deg=g_roll, frame=AngleFrame.EARTH)
        if record.drone_ypr is not None:
            yaw, pitch, roll = level_pitch(*record.drone_ypr)
        else:
            yaw, pitch, roll = (gimbal.yaw_deg if gimbal else 0.0), 0.0, 0.0
        return Telemetry(
            id=sample_id(asset, TelemetrySource.SRT, sample_time),
            asset=asset,
            sample_time=sample_time,
            source=TelemetrySource.SRT,
            position=GeoPosition(lat=record.lat, lon=record.lon, alt_m=alt_m, alt_ref=alt_ref),
            platform=Attitude(yaw_deg=yaw % 360.0, pitch_deg=pitch, roll_deg=roll),
            gimbal=gimbal,
            camera=CameraState(zoom=record.zoom) if record.zoom is not None else None,
        )
    except ValidationError as exc:
        problem(f"values out of range: {validation_detail(exc)}")
        return None
