"""One tracked object's event state: class votes, best score, sightings, downsampled trajectory, motion."""

from __future__ import annotations

import hashlib
import math
from collections import Counter
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

from shared.contracts.common import ObjectClass
from shared.contracts.events import ClassVote, EventPhase, ObjectEvent, Sighting, TrajectoryPoint
from shared.contracts.localization import LocalizedObject

MIN_MOTION_S = 0.5
M_PER_DEG = 111_195.0
RECENT_IDS = 64
"""Ids of an event's newest fixes kept with its state: a fix another instance absorbed already (stored, not yet
acknowledged when it died, so delivered again) is recognised and not counted twice."""


def event_id(asset: str, camera: str, object_id: str, first_seen: datetime) -> str:
    """A stable id of one object's event: the same fixes always give the same id (idempotent storage)."""
    text = f"{asset}/{camera}/{object_id}/{first_seen.isoformat()}"
    return hashlib.sha1(text.encode(), usedforsecurity=False).hexdigest()[:32]


@dataclass
class EventState:
    """What the lifecycle knows of one object's event between fixes."""

    event_id: str
    first: LocalizedObject
    last: LocalizedObject
    seen_wall: float
    fixes: int = 1
    votes: Counter[ObjectClass] = field(default_factory=Counter)
    best_score: float = 0.0
    best_frame_seq: int = 0
    sightings: dict[tuple[str, str], None] = field(default_factory=dict)
    trajectory: list[TrajectoryPoint] = field(default_factory=list)
    speed_mps: float | None = None
    heading_deg: float | None = None
    zones: list[str] = field(default_factory=list)
    """Zones the object is inside now."""
    published_wall: float = float("-inf")
    announced: bool = False
    best_fix: LocalizedObject | None = None
    best_dirty: bool = False
    recent: list[str] = field(default_factory=list)
    """Ids of the newest fixes absorbed (at most ``RECENT_IDS``)."""
    stored_fixes: int = 0
    """``fixes`` when the event was last stored."""

    @classmethod
    def start(cls, fix: LocalizedObject, wall: float) -> EventState:
        """The state of a new event from its first fix."""
        state = cls(event_id(fix.asset, fix.camera, fix.object_id, fix.capture_time), fix, fix, wall)
        state.votes[fix.label] += 1
        state.recent.append(fix.id)
        state.sightings[(fix.asset, fix.camera)] = None
        state.best_score, state.best_frame_seq = fix.score, fix.frame_seq
        state.best_fix, state.best_dirty = fix, True
        state.trajectory.append(
            TrajectoryPoint(
                time=fix.capture_time, lat=fix.position.lat, lon=fix.position.lon, ce90_m=fix.uncertainty.ce90_m
            )
        )
        state._motion(fix)
        return state

    def add(self, fix: LocalizedObject, wall: float, *, trajectory_interval_s: float, trajectory_max: int) -> None:
        """Absorb one fix (fixes older than the newest are counted but do not move the object)."""
        self.fixes += 1
        self.seen_wall = wall
        self.votes[fix.label] += 1
        self.recent.append(fix.id)
        if len(self.recent) > RECENT_IDS:
            del self.recent[0]
        self.sightings.setdefault((fix.asset, fix.camera), None)
        if fix.score > self.best_score:
            self.best_score, self.best_frame_seq = fix.score, fix.frame_seq
            self.best_fix, self.best_dirty = fix, True
        if fix.capture_time <= self.last.capture_time:
            return
        self.last = fix
        self._motion(fix)
        point = TrajectoryPoint(
            time=fix.capture_time, lat=fix.position.lat, lon=fix.position.lon, ce90_m=fix.uncertainty.ce90_m
        )
        since = (fix.capture_time - self.trajectory[-1].time).total_seconds() if self.trajectory else None
        if since is None or since >= trajectory_interval_s:
            self.trajectory.append(point)
            if len(self.trajectory) > trajectory_max:
                self.trajectory = self.trajectory[:1] + self.trajectory[2::2]

    def _motion(self, fix: LocalizedObject) -> None:
        """Speed and heading from the fix, else from the newest kept trajectory point (local flat earth)."""
        if fix.speed_mps is not None:
            self.speed_mps, self.heading_deg = fix.speed_mps, fix.heading_deg
            return
        if not self.trajectory:
            return
        anchor = self.trajectory[-1]
        span = (fix.capture_time - anchor.time).total_seconds()
        if span < MIN_MOTION_S:
            return
        dn = (fix.position.lat - anchor.lat) * M_PER_DEG
        de = (fix.position.lon - anchor.lon) * M_PER_DEG * math.cos(math.radians(anchor.lat))
        self.speed_mps = min(200.0, math.hypot(de, dn) / span)
        self.heading_deg = math.degrees(math.atan2(de, dn)) % 360.0 if self.speed_mps > 0 else None

    @property
    def label(self) -> ObjectClass:
        """The class with the most votes (ties: the class seen first)."""
        return self.votes.most_common(1)[0][0]

    def message(self, phase: EventPhase) -> ObjectEvent:
        """The event as it stands, in ``phase``."""
        last = self.last
        heading = None if self.heading_deg is None else self.heading_deg % 360.0
        if heading is not None and heading >= 360.0:
            heading = 0.0
        return ObjectEvent(
            id=f"{self.event_id}-{phase.value}-{self.fixes}",
            event_id=self.event_id,
            phase=phase,
            object_id=last.object_id,
            asset=self.first.asset,
            camera=self.first.camera,
            label=self.label,
            votes=[ClassVote(label=k, votes=v) for k, v in self.votes.most_common()],
            first_seen=self.first.capture_time,
            last_seen=last.capture_time,
            fixes=self.fixes,
            best_score=self.best_score,
            best_frame_seq=self.best_frame_seq,
            sightings=[Sighting(asset=a, camera=c) for a, c in self.sightings],
            position=last.position,
            ce90_m=last.uncertainty.ce90_m,
            le90_m=last.uncertainty.le90_m,
            speed_mps=self.speed_mps,
            heading_deg=heading,
            trajectory=list(self.trajectory),
            zones=list(self.zones),
        )

    def to_doc(self) -> dict[str, Any]:
        """Everything needed to go on with the event elsewhere (JSON types only); see :meth:`from_doc`."""
        return {
            "event_id": self.event_id,
            "first": self.first.model_dump(mode="json"),
            "last": self.last.model_dump(mode="json"),
            "fixes": self.fixes,
            "votes": [[label.value, n] for label, n in self.votes.items()],
            "best_score": self.best_score,
            "best_frame_seq": self.best_frame_seq,
            "best_fix": None if self.best_fix is None else self.best_fix.model_dump(mode="json"),
            "sightings": [list(s) for s in self.sightings],
            "trajectory": [p.model_dump(mode="json") for p in self.trajectory],
            "speed_mps": self.speed_mps,
            "heading_deg": self.heading_deg,
            "zones": list(self.zones),
            "recent": list(self.recent),
        }

    @classmethod
    def from_doc(cls, doc: dict[str, Any], wall: float) -> EventState:
        """An event's state as :meth:`to_doc` stored it, announced already and seen at ``wall`` (taken over now)."""
        best = doc.get("best_fix")
        return cls(
            event_id=str(doc["event_id"]),
            first=LocalizedObject.model_validate(doc["first"]),
            last=LocalizedObject.model_validate(doc["last"]),
            seen_wall=wall,
            fixes=int(doc["fixes"]),
            votes=Counter({ObjectClass(label): int(n) for label, n in doc["votes"]}),
            best_score=float(doc["best_score"]),
            best_frame_seq=int(doc["best_frame_seq"]),
            sightings={(str(a), str(c)): None for a, c in doc["sightings"]},
            trajectory=[TrajectoryPoint.model_validate(p) for p in doc["trajectory"]],
            speed_mps=doc.get("speed_mps"),
            heading_deg=doc.get("heading_deg"),
            zones=[str(z) for z in doc.get("zones", [])],
            published_wall=wall,
            announced=True,
            best_fix=None if best is None else LocalizedObject.model_validate(best),
            recent=[str(i) for i in doc.get("recent", [])],
            stored_fixes=int(doc["fixes"]),
        )
