"""The lifecycle of object events: fixes in, new/update/end events and alerts out, a batch at a time."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from services.backend.lifecycle.presence import Presence
from services.backend.lifecycle.ratelimit import RuleLimiter
from services.backend.lifecycle.rules import ZoneRule, alert_id, evaluate
from services.backend.lifecycle.state import EventState
from shared.contracts.assets import AssetStatus, Availability, CameraInfo, StreamState
from shared.contracts.events import Alert, AlertKind, EventPhase, ObjectEvent, Severity
from shared.contracts.localization import FixSource, LocalizedObject
from shared.contracts.recordings import RecordingState

logger = logging.getLogger(__name__)

Key = tuple[str, str, str]
STOPPED = frozenset({StreamState.STALLED, StreamState.FAILED})
NOT_RECORDING = frozenset({RecordingState.DISK_LOW, RecordingState.ERROR})


@dataclass(frozen=True, slots=True)
class LifecycleSettings:
    """How events are grouped, ended and announced."""

    end_after_s: float = 10.0
    update_interval_s: float = 1.0
    trajectory_interval_s: float = 1.0
    trajectory_max: int = 600
    hysteresis_m: float = 3.0
    presence_memory_s: float = 60.0
    rule_max_alerts: int = 20
    rule_window_s: float = 60.0
    durable: bool = False
    """Store every changed event at each batch with its whole state (``Outcome.saved``), not only when it is
    published, so that another instance can take the object over from the database (partitioned lifecycle)."""


@dataclass
class Outcome:
    """What a batch produced: events to store (newest state of each), events to publish, alerts raised."""

    stored: dict[str, ObjectEvent] = field(default_factory=dict)
    published: list[ObjectEvent] = field(default_factory=list)
    alerts: list[Alert] = field(default_factory=list)
    states: dict[str, EventState] = field(default_factory=dict)
    best: dict[str, LocalizedObject] = field(default_factory=dict)
    """Fixes that became their event's best since the last take (for snapshots)."""
    saved: dict[str, dict[str, Any]] = field(default_factory=dict)
    """The whole state of each running event stored (durable lifecycle): its fields and the object's stays."""
    asset_states: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Assets whose availability or streams changed (durable lifecycle): the states their alerts compare with."""

    def __bool__(self) -> bool:
        return bool(self.stored or self.published or self.alerts or self.asset_states)


class Lifecycle:
    """Groups localized fixes into one event per (asset, camera, track id) and raises alerts; thread-safe.

    Only fixes of tracks make objects: a fix of a detection no tracker confirmed (no stable id) is counted
    in ``untracked`` and left. Alerts pass the presence table (one per object, zone and stay, with boundary
    hysteresis) and the per-rule rate limit (repeats grouped).
    """

    def __init__(
        self,
        settings: LifecycleSettings,
        zones: Callable[[], Sequence[ZoneRule]],
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.settings = settings
        self.zones = zones
        self.clock = clock
        self.active: dict[Key, EventState] = {}
        self.assets: dict[str, Availability] = {}
        self.streams: dict[tuple[str, str], StreamState] = {}
        self.recordings: dict[tuple[str, str], RecordingState | None] = {}
        self._assets_dirty: set[str] = set()
        self._dirty: dict[str, EventState] = {}
        self._ended: list[ObjectEvent] = []
        self._alerts: list[Alert] = []
        self.presence = Presence(settings.hysteresis_m, settings.presence_memory_s)
        self.limiter = RuleLimiter(settings.rule_max_alerts, settings.rule_window_s)
        self.untracked = 0
        self.repeated = 0
        """Fixes delivered again that the event had absorbed already (another instance's, or this one's)."""
        self._lock = threading.Lock()

    def observe(self, fix: LocalizedObject) -> None:
        """Absorb one fix of a track: a new event, or an update of the object's running one."""
        if not fix.tracked and fix.source is not FixSource.TRACK:
            with self._lock:
                self.untracked += 1
            return
        key = (fix.asset, fix.camera, fix.object_id)
        wall = self.clock()
        zones = self.zones()
        with self._lock:
            state = self.active.get(key)
            if state is not None and fix.id in state.recent:
                self.repeated += 1
                return
            gap = None if state is None else (fix.capture_time - state.last.capture_time).total_seconds()
            if state is not None and gap is not None and gap > self.settings.end_after_s:
                self._end(key, state)
                state = None
            if state is None:
                state = EventState.start(fix, wall)
                self.active[key] = state
            else:
                state.add(
                    fix,
                    wall,
                    trajectory_interval_s=self.settings.trajectory_interval_s,
                    trajectory_max=self.settings.trajectory_max,
                )
            self._alerts += self.limiter.admit(evaluate(state, zones, self.presence, wall), wall)
            self._dirty[state.event_id] = state

    def asset_status(self, status: AssetStatus) -> None:
        """An asset that was online and reports offline raises an alert; so does a stream that stops."""
        raised: list[Alert] = []
        wall = self.clock()
        with self._lock:
            before = self.assets.get(status.asset)
            self.assets[status.asset] = status.state
            for camera in status.cameras:
                key = (status.asset, camera.camera)
                was = self.streams.get(key)
                self.streams[key] = camera.stream
                if camera.stream in STOPPED and was is not None and was not in STOPPED:
                    detail = f": {camera.detail}" if camera.detail else ""
                    raised.append(
                        Alert(
                            id=alert_id(AlertKind.STREAM_STALLED, status.asset, camera.camera, status.id),
                            kind=AlertKind.STREAM_STALLED,
                            severity=Severity.WARNING,
                            message=f"stream {status.asset}/{camera.camera} {camera.stream.value}{detail}"[:500],
                            raised_at=status.timestamp,
                            asset=status.asset,
                        )
                    )
                seen, recorded = key in self.recordings, self.recordings.get(key)
                self.recordings[key] = camera.recording
                if camera.recording in NOT_RECORDING and seen and recorded not in NOT_RECORDING:
                    raised.append(_recording_stopped(status, camera))
            if before is Availability.ONLINE and status.state is Availability.OFFLINE:
                reason = f": {status.reason}" if status.reason else ""
                raised.append(
                    Alert(
                        id=alert_id(AlertKind.ASSET_OFFLINE, status.asset, status.id),
                        kind=AlertKind.ASSET_OFFLINE,
                        severity=Severity.CRITICAL,
                        message=f"asset {status.asset} went offline{reason}"[:500],
                        raised_at=status.timestamp,
                        asset=status.asset,
                    )
                )
            self._alerts += self.limiter.admit(raised, wall)
            if self.settings.durable:
                self._assets_dirty.add(status.asset)

    def expire(self) -> None:
        """End every event unseen for too long, raise the rate limit's closed groups, forget old presences."""
        now = self.clock()
        zone_ids = {z.zone_id for z in self.zones()}
        with self._lock:
            for key, state in list(self.active.items()):
                if now - state.seen_wall > self.settings.end_after_s:
                    self._end(key, state)
            self._alerts += self.limiter.flush(now)
            self.presence.prune(now, zone_ids)

    def _end(self, key: Key, state: EventState) -> None:
        del self.active[key]
        self._dirty.pop(state.event_id, None)
        self._ended.append(state.message(EventPhase.END))

    def take(self) -> Outcome:
        """What is due since the last take: new events and ends, updates at most once per interval, alerts.

        An event's updates are stored and published together, at most once per ``update_interval_s``: the
        rest wait in the dirty set for a later take (the sweep takes too, so the newest state lands soon).
        """
        wall = self.clock()
        out = Outcome()
        with self._lock:
            dirty, ended, alerts = self._dirty, self._ended, self._alerts
            self._dirty, self._ended, self._alerts = {}, [], []
            out.asset_states = {asset: self._asset_doc(asset) for asset in sorted(self._assets_dirty)}
            self._assets_dirty = set()
        later: dict[str, EventState] = {}
        for state in dirty.values():
            if state.best_dirty and state.best_fix is not None:
                out.best[state.event_id] = state.best_fix
                state.best_dirty = False
            due = not state.announced or wall - state.published_wall >= self.settings.update_interval_s
            if not due:
                later[state.event_id] = state  # published (and, unless durable, stored) with a later take
                if not self.settings.durable or state.stored_fixes == state.fixes:
                    continue
            message = state.message(EventPhase.UPDATE if state.announced else EventPhase.NEW)
            out.stored[state.event_id] = message
            out.states[state.event_id] = state
            if self.settings.durable:
                out.saved[state.event_id] = self._saved(state)
            if due:
                out.published.append(message)
        if later:
            with self._lock:
                active = {st.event_id for st in self.active.values()}
                for event_id, state in later.items():
                    if event_id in active:
                        self._dirty.setdefault(event_id, state)
        for message in ended:
            out.stored[message.event_id] = message
            out.published.append(message)
        out.alerts = alerts
        return out

    def _asset_doc(self, asset: str) -> dict[str, Any]:
        """What the asset's next status is compared with: availability, and per camera stream and recording."""
        streams = {camera: stream.value for (a, camera), stream in self.streams.items() if a == asset}
        recordings = {c: None if r is None else r.value for (a, c), r in self.recordings.items() if a == asset}
        return {"state": self.assets[asset].value, "streams": streams, "recordings": recordings}

    def _saved(self, state: EventState) -> dict[str, Any]:
        first = state.first
        with self._lock:
            stays = self.presence.export((first.asset, first.camera, first.object_id))
        return {**state.to_doc(), "stays": stays}

    def resume(self, saved: Iterable[dict[str, Any]], assets: dict[str, dict[str, Any]]) -> int:
        """Go on with events another instance ran (their ``Outcome.saved`` documents) and with the asset states its
        alerts compared with (``Outcome.asset_states``); returns how many events were taken over."""
        wall = self.clock()
        count = 0
        with self._lock:
            for doc in saved:
                try:
                    state = EventState.from_doc(doc, wall)
                except (KeyError, TypeError, ValueError) as exc:  # a document no instance of this version wrote
                    logger.error("event state %s cannot be taken over, left: %s", doc.get("event_id"), exc)
                    continue
                key = (state.first.asset, state.first.camera, state.last.object_id)
                current = self.active.get(key)
                if current is not None and current.event_id != state.event_id:
                    continue  # this instance began a newer event of the object already
                self.active[key] = state
                self.presence.restore(key, doc.get("stays", {}), wall)
                count += 1
            for asset, doc in assets.items():
                self.assets.setdefault(asset, Availability(doc["state"]))
                for camera, stream in doc.get("streams", {}).items():
                    self.streams.setdefault((asset, camera), StreamState(stream))
                for camera, recording in doc.get("recordings", {}).items():
                    known = None if recording is None else RecordingState(recording)
                    self.recordings.setdefault((asset, camera), known)
        return count

    def forget(self, owned: Callable[[str], bool]) -> int:
        """Drop the events, stays and asset states of every asset ``owned`` names (another instance takes them
        over; what they changed is stored already); returns how many events were dropped."""
        with self._lock:
            keys = [k for k in self.active if owned(k[0])]
            for key in keys:
                state = self.active.pop(key)
                self._dirty.pop(state.event_id, None)
            self.presence.forget(lambda k: owned(k[0]))
            for asset in [a for a in self.assets if owned(a)]:
                del self.assets[asset]
                self._assets_dirty.discard(asset)
            for key2 in [k for k in self.streams if owned(k[0])]:
                del self.streams[key2]
            for key2 in [k for k in self.recordings if owned(k[0])]:
                del self.recordings[key2]
        return len(keys)

    def committed(self, outcome: Outcome) -> None:
        """The outcome is stored and published: its new events count as announced."""
        wall = self.clock()
        with self._lock:
            for stored in outcome.states.values():
                stored.stored_fixes = stored.fixes
            for message in outcome.published:
                state = outcome.states.get(message.event_id)
                if state is not None:
                    state.announced, state.published_wall = True, wall

    def restore(self, outcome: Outcome) -> None:
        """Put back what a failed write could not store, so the next take tries again."""
        with self._lock:
            self._alerts = outcome.alerts + self._alerts
            self._assets_dirty |= set(outcome.asset_states)
            active = {s.event_id for s in self.active.values()}
            for event_id, state in outcome.states.items():
                if event_id in active:
                    self._dirty.setdefault(event_id, state)
                    state.best_dirty = state.best_dirty or event_id in outcome.best
            ends = [m for m in outcome.stored.values() if m.phase is EventPhase.END]
            self._ended = ends + self._ended


def _recording_stopped(status: AssetStatus, camera: CameraInfo) -> Alert:
    """The alert of a camera whose recording stopped (disk low, a write error); live video goes on."""
    state = camera.recording.value.replace("_", " ") if camera.recording is not None else "stopped"
    detail = f": {camera.recording_detail}" if camera.recording_detail else ""
    return Alert(
        id=alert_id(AlertKind.RECORDING_STOPPED, status.asset, camera.camera, status.id),
        kind=AlertKind.RECORDING_STOPPED,
        severity=Severity.WARNING,
        message=f"recording of {status.asset}/{camera.camera} stopped ({state}){detail}"[:500],
        raised_at=status.timestamp,
        asset=status.asset,
    )
