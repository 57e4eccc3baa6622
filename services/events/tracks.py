"""Localized fixes of tracked objects (multi-object track ids, or the officer's single-object tracks) as CoT."""

from __future__ import annotations

from datetime import timedelta

from services.events.codes import HOW_MACHINE, object_type
from services.events.config import EventsSettings
from services.events.cot import Cot, Motion, Outgoing, height_above_ellipsoid
from shared.contracts.localization import FixSource, LocalizedObject


def is_tracked(fix: LocalizedObject) -> bool:
    """Whether the fix belongs to a track (a stable object id), not to one frame's untracked detection."""
    return fix.tracked or fix.source is FixSource.TRACK


def track_uid(prefix: str, fix: LocalizedObject) -> str:
    """The CoT uid of a track: one per (asset, camera, source, track id)."""
    return f"{prefix}-track-{fix.asset}-{fix.camera}-{fix.source.value}-{fix.object_id}"


def track_cot(fix: LocalizedObject, settings: EventsSettings, video_url: str | None) -> Outgoing:
    """One fix of a track: ce/le from its CE90/LE90, speed and course once localization knows them."""
    motion = None
    if fix.speed_mps is not None and fix.heading_deg is not None:
        motion = Motion(fix.heading_deg, fix.speed_mps)
    what = "track" if fix.source is FixSource.TRACK else "mot"
    cot = Cot(
        uid=track_uid(settings.uid_prefix, fix),
        type=object_type(fix.label, settings.affiliation),
        how=HOW_MACHINE,
        time=fix.timestamp,
        start=fix.capture_time,
        stale=fix.capture_time + timedelta(seconds=settings.track_stale_s),
        lat=fix.position.lat,
        lon=fix.position.lon,
        hae=height_above_ellipsoid(fix.position),
        ce=fix.uncertainty.ce90_m,
        le=fix.uncertainty.le90_m,
        callsign=f"{fix.label.value} {what} {fix.object_id}",
        remarks=f"{what} {fix.object_id} by {fix.asset}/{fix.camera}; frame {fix.frame_seq}; score {fix.score:.2f}",
        motion=motion,
        video_url=video_url,
    )
    return Outgoing(cot)
