"""Object events (one per tracked object, from the back end's lifecycle) as CoT items."""

from __future__ import annotations

from datetime import timedelta

from services.events.codes import HOW_MACHINE, object_type
from services.events.config import EventsSettings
from services.events.cot import Cot, Motion, Outgoing, height_above_ellipsoid
from shared.contracts.events import EventPhase, ObjectEvent


def event_uid(prefix: str, event: ObjectEvent) -> str:
    """The CoT uid of an object event: stable over its lifecycle."""
    return f"{prefix}-{event.event_id}"


def event_cot(event: ObjectEvent, settings: EventsSettings, video_url: str | None) -> Outgoing:
    """One object event; an ended event is stale at once (so clients drop it) and always goes out."""
    ended = event.phase is EventPhase.END
    start = event.last_seen
    motion = None
    if event.speed_mps is not None and event.heading_deg is not None:
        motion = Motion(event.heading_deg, event.speed_mps)
    cameras = ", ".join(f"{s.asset}/{s.camera}" for s in event.sightings)
    cot = Cot(
        uid=event_uid(settings.uid_prefix, event),
        type=object_type(event.label, settings.affiliation),
        how=HOW_MACHINE,
        time=event.timestamp,
        start=start,
        stale=start if ended else start + timedelta(seconds=settings.stale_s),
        lat=event.position.lat,
        lon=event.position.lon,
        hae=height_above_ellipsoid(event.position),
        ce=event.ce90_m,
        le=event.le90_m,
        callsign=f"{event.label.value} {event.object_id}",
        remarks=f"{event.phase.value}; best score {event.best_score:.2f}; seen by {cameras}",
        motion=motion,
        video_url=video_url,
    )
    return Outgoing(cot, force=ended)
