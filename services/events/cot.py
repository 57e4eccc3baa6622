"""Cursor-on-Target 2.0 XML for object events: type codes by class, ce/le from CE90/LE90, stale times, motion."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from datetime import UTC, datetime, timedelta

from shared.contracts.common import AltitudeReference, ObjectClass
from shared.contracts.events import EventPhase, ObjectEvent

# Affiliation unknown ("u"): INUS does not know friend from foe. Ground unit / ground vehicle / sea surface.
TYPES: dict[ObjectClass, str] = {
    ObjectClass.PERSON: "a-u-G-U-C-I",
    ObjectClass.VEHICLE: "a-u-G-E-V",
    ObjectClass.VESSEL: "a-u-S",
    ObjectClass.UNKNOWN: "a-u-G",
}
HOW = "m-g"
UNKNOWN = "9999999.0"
"""CoT's value for a quantity that is not known."""


def cot_time(t: datetime) -> str:
    """CoT's UTC time format, to the millisecond."""
    u = t.astimezone(UTC)
    return u.strftime("%Y-%m-%dT%H:%M:%S.") + f"{u.microsecond // 1000:03d}Z"


def event_xml(event: ObjectEvent, *, uid_prefix: str, stale_s: float) -> bytes:
    """One object event as a CoT event; an ended event is stale at once, so clients drop it."""
    now = event.last_seen
    stale = now if event.phase is EventPhase.END else now + timedelta(seconds=stale_s)
    root = ET.Element(
        "event",
        version="2.0",
        uid=f"{uid_prefix}-{event.event_id}",
        type=TYPES[event.label],
        how=HOW,
        time=cot_time(event.timestamp),
        start=cot_time(now),
        stale=cot_time(stale),
    )
    above_ellipsoid = event.position.alt_ref is AltitudeReference.ELLIPSOID
    ET.SubElement(
        root, "point", lat=f"{event.position.lat:.7f}", lon=f"{event.position.lon:.7f}",
        hae=f"{event.position.alt_m:.1f}" if above_ellipsoid else UNKNOWN, ce=f"{event.ce90_m:.1f}",
        le=f"{event.le90_m:.1f}",
    )  # fmt: skip
    detail = ET.SubElement(root, "detail")
    if event.speed_mps is not None:
        course = event.heading_deg if event.heading_deg is not None else 0.0
        ET.SubElement(detail, "track", course=f"{course:.1f}", speed=f"{event.speed_mps:.2f}")
    ET.SubElement(detail, "contact", callsign=f"{event.label.value} {event.object_id}"[:64])
    remarks = ET.SubElement(detail, "remarks")
    cameras = ", ".join(f"{s.asset}/{s.camera}" for s in event.sightings)
    remarks.text = f"{event.phase.value}; best score {event.best_score:.2f}; seen by {cameras}"
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)
