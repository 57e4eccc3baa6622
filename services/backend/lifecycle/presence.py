"""Which zones each object is in, with hysteresis on the boundary, kept per object beyond one event.

An object enters a zone when a fix is at least ``margin_m`` inside its boundary, and leaves it when a fix is
at least ``margin_m`` outside: fixes that wander along the boundary (localization noise, a walk along a
fence) flip nothing. A stay (one entry until the exit) is what an alert rule alerts once on. The table is
kept per object, not per event, so an object whose event ended and began again while inside does not enter
again; an object unseen for ``memory_s`` is forgotten.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

from services.backend.lifecycle.geometry import Ring, boundary_distance_m

ObjectKey = tuple[str, str, str]


@dataclass
class Stay:
    """One object's time inside one zone, from its entry; ``alerted`` are the alert kinds it raised."""

    entered: datetime
    alerted: set[str] = field(default_factory=set)


@dataclass
class _Object:
    stays: dict[str, Stay] = field(default_factory=dict)
    seen_wall: float = 0.0


class Presence:
    """Zone membership of every object seen lately."""

    def __init__(self, margin_m: float, memory_s: float) -> None:
        self.margin_m = margin_m
        self.memory_s = memory_s
        self._objects: dict[ObjectKey, _Object] = {}

    def update(
        self, key: ObjectKey, zone_id: str, rings: Sequence[Ring], lon: float, lat: float, when: datetime, wall: float
    ) -> Stay | None:
        """The object's stay in the zone after this fix (None when it is outside)."""
        entry = self._objects.setdefault(key, _Object())
        entry.seen_wall = wall
        depth = boundary_distance_m(lon, lat, rings)
        stay = entry.stays.get(zone_id)
        if stay is None and depth >= self.margin_m:
            stay = entry.stays[zone_id] = Stay(when)
        elif stay is not None and depth <= -self.margin_m:
            del entry.stays[zone_id]
            stay = None
        return stay

    def inside(self, key: ObjectKey) -> list[str]:
        """The zones the object is in now."""
        entry = self._objects.get(key)
        return sorted(entry.stays) if entry else []

    def export(self, key: ObjectKey) -> dict[str, dict[str, Any]]:
        """The object's stays as JSON (zone id -> entry time and alerted kinds), to store with its event."""
        entry = self._objects.get(key)
        if entry is None:
            return {}
        return {z: {"entered": s.entered.isoformat(), "alerted": sorted(s.alerted)} for z, s in entry.stays.items()}

    def restore(self, key: ObjectKey, stays: dict[str, dict[str, Any]], wall: float) -> None:
        """Take an object's stays as :meth:`export` gave them (another instance had the object until now)."""
        entry = self._objects.setdefault(key, _Object())
        entry.seen_wall = wall
        for zone_id, stay in stays.items():
            entry.stays[zone_id] = Stay(datetime.fromisoformat(stay["entered"]), set(stay["alerted"]))

    def forget(self, which: Callable[[ObjectKey], bool]) -> None:
        """Drop the objects ``which`` names (another instance takes them over)."""
        for key in [k for k in self._objects if which(k)]:
            del self._objects[key]

    def prune(self, wall: float, zone_ids: set[str]) -> None:
        """Forget objects unseen for ``memory_s`` and stays in zones that no longer exist."""
        for key, entry in list(self._objects.items()):
            if wall - entry.seen_wall > self.memory_s:
                del self._objects[key]
                continue
            for zone_id in [z for z in entry.stays if z not in zone_ids]:
                del entry.stays[zone_id]
