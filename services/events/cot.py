"""Cursor-on-Target 2.0 XML: one ``Cot`` item (what every mapping produces) serialized as a CoT event."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from datetime import UTC, datetime

from shared.contracts.common import AltitudeReference, GeoPosition

UNKNOWN = "9999999.0"
"""CoT's value for a quantity that is not known (hae, ce, le)."""
MAX_CALLSIGN = 64


def cot_time(t: datetime) -> str:
    """CoT's UTC time format, to the millisecond."""
    u = t.astimezone(UTC)
    return u.strftime("%Y-%m-%dT%H:%M:%S.") + f"{u.microsecond // 1000:03d}Z"


def height_above_ellipsoid(position: GeoPosition) -> float | None:
    """The position's height above the WGS84 ellipsoid, or None when it is measured from something else."""
    return position.alt_m if position.alt_ref is AltitudeReference.ELLIPSOID else None


def course_speed(north_mps: float, east_mps: float) -> tuple[float, float]:
    """Course over ground (deg from true north, clockwise) and speed (m/s) of a horizontal velocity."""
    return wrap_course(math.degrees(math.atan2(east_mps, north_mps))), math.hypot(north_mps, east_mps)


def wrap_course(course_deg: float) -> float:
    """A course in [0, 360): the float modulo of an angle a hair below 0 is 360.0 itself."""
    wrapped = course_deg % 360.0
    return 0.0 if wrapped >= 360.0 else wrapped


@dataclass(frozen=True, slots=True)
class Motion:
    """Course over ground and speed: CoT's ``detail/track``."""

    course_deg: float
    speed_mps: float


@dataclass(frozen=True, slots=True)
class Cot:
    """One CoT item: identity, times, point with its errors, and the details TAK shows."""

    uid: str
    type: str
    how: str
    time: datetime
    start: datetime
    stale: datetime
    lat: float
    lon: float
    hae: float | None
    ce: float | None
    le: float | None
    callsign: str
    remarks: str
    motion: Motion | None = None
    video_url: str | None = None
    extra: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = field(default=())
    """Further ``detail`` children as (tag, ((attribute, value), ...))."""


@dataclass(frozen=True, slots=True)
class Outgoing:
    """A CoT item and whether it must go out inside its uid's rate-limit interval (a change TAK must see)."""

    cot: Cot
    force: bool = False


def _number(value: float | None, digits: int) -> str:
    return UNKNOWN if value is None else f"{value:.{digits}f}"


def course_text(course_deg: float) -> str:
    """A course as CoT writes it: one decimal, in [0, 360) after rounding (359.96 is 0.0, never 360.0)."""
    return f"{wrap_course(round(course_deg, 1)):.1f}"


def to_xml(cot: Cot) -> bytes:
    """The CoT 2.0 ``event`` document (UTF-8, with an XML declaration); stale is never before start."""
    stale = max(cot.stale, cot.start)
    root = ET.Element(
        "event",
        version="2.0",
        uid=cot.uid,
        type=cot.type,
        how=cot.how,
        time=cot_time(cot.time),
        start=cot_time(cot.start),
        stale=cot_time(stale),
    )
    ET.SubElement(
        root,
        "point",
        lat=f"{cot.lat:.7f}",
        lon=f"{cot.lon:.7f}",
        hae=_number(cot.hae, 1),
        ce=_number(cot.ce, 1),
        le=_number(cot.le, 1),
    )
    detail = ET.SubElement(root, "detail")
    if cot.motion is not None:
        ET.SubElement(detail, "track", course=course_text(cot.motion.course_deg), speed=f"{cot.motion.speed_mps:.2f}")
    ET.SubElement(detail, "contact", callsign=cot.callsign[:MAX_CALLSIGN])
    if cot.video_url is not None:
        ET.SubElement(detail, "__video", url=cot.video_url)
    for tag, attributes in cot.extra:
        ET.SubElement(detail, tag, dict(attributes))
    ET.SubElement(detail, "remarks").text = cot.remarks
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)
