"""Zones as rules: which classes they watch, and the alerts an event raises by entering, loitering or speeding."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from services.backend.lifecycle.geometry import Ring
from services.backend.lifecycle.presence import Presence, Stay
from services.backend.lifecycle.state import EventState
from shared.contracts.common import ObjectClass
from shared.contracts.events import Alert, AlertKind, Severity


def alert_id(kind: AlertKind, *parts: str) -> str:
    """A deterministic alert id: one cause (kind, object, zone, stay) raises one alert, even when replayed."""
    text = "/".join((kind.value, *parts))
    return hashlib.sha1(text.encode(), usedforsecurity=False).hexdigest()[:32]


@dataclass(frozen=True, slots=True)
class ZoneRule:
    """A stored zone as the lifecycle evaluates it."""

    zone_id: str
    name: str
    rings: Sequence[Ring]
    classes: frozenset[ObjectClass]
    on_entry: bool
    dwell_s: float | None
    max_speed_mps: float | None
    severity: Severity

    @classmethod
    def from_doc(cls, doc: dict[str, Any]) -> ZoneRule:
        """A zone document of the store as a rule."""
        return cls(
            zone_id=str(doc["_id"]),
            name=str(doc["name"]),
            rings=doc["geometry"]["coordinates"],
            classes=frozenset(ObjectClass(c) for c in doc.get("classes") or ()),
            on_entry=bool(doc.get("on_entry", True)),
            dwell_s=doc.get("dwell_s"),
            max_speed_mps=doc.get("max_speed_mps"),
            severity=Severity(doc.get("severity", Severity.WARNING)),
        )

    def watches(self, label: ObjectClass) -> bool:
        """Whether the zone alerts on this class (no classes: every class)."""
        return not self.classes or label in self.classes


def evaluate(state: EventState, zones: Sequence[ZoneRule], presence: Presence, wall: float) -> list[Alert]:
    """Update which zones the object is in and return the alerts its newest fix raises (each once per stay).

    A stay is one entry until the exit (with the presence table's hysteresis): an object raises one
    ``zone_entry`` per zone until it leaves, and its loitering and speeding alerts once per stay.
    """
    fix = state.last
    now = fix.capture_time
    key = (fix.asset, fix.camera, fix.object_id)
    raised: list[Alert] = []
    label = state.label
    for zone in zones:
        stay = presence.update(key, zone.zone_id, zone.rings, fix.position.lon, fix.position.lat, now, wall)
        if stay is None or not zone.watches(label):
            continue
        what = f"{label.value} {fix.object_id}"
        if zone.on_entry:
            raised += _once(state, stay, zone, AlertKind.ZONE_ENTRY, f"{what} entered zone {zone.name}")
        if zone.dwell_s is not None and (now - stay.entered).total_seconds() >= zone.dwell_s:
            text = f"{what} in zone {zone.name} for {zone.dwell_s:g} s"
            raised += _once(state, stay, zone, AlertKind.LOITERING, text)
        if zone.max_speed_mps is not None and state.speed_mps is not None and state.speed_mps > zone.max_speed_mps:
            text = f"{what} at {state.speed_mps:.1f} m/s in zone {zone.name} (limit {zone.max_speed_mps:g})"
            raised += _once(state, stay, zone, AlertKind.SPEEDING, text)
    state.zones = presence.inside(key)
    return raised


def _once(state: EventState, stay: Stay, zone: ZoneRule, kind: AlertKind, text: str) -> list[Alert]:
    """The alert of ``kind`` for this stay, unless the stay raised it already."""
    if kind.value in stay.alerted:
        return []
    stay.alerted.add(kind.value)
    fix = state.last
    return [
        Alert(
            id=alert_id(kind, fix.asset, fix.camera, fix.object_id, zone.zone_id, stay.entered.isoformat()),
            kind=kind,
            severity=zone.severity,
            message=text[:500],
            raised_at=fix.capture_time,
            event_id=state.event_id,
            zone_id=zone.zone_id,
            asset=fix.asset,
            label=state.label,
            position=fix.position,
        )
    ]
