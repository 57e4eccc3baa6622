"""Single-object tracking sessions per camera: start on the officer's box, follow, lose, re-acquire, stop."""

from __future__ import annotations

import dataclasses
import logging
import uuid
from collections import deque
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from services.tracking import appearance
from services.tracking.boxes import (
    Box,
    InvalidBox,
    ScoredBox,
    center_distance,
    inside_fraction,
    iou,
    validate_box,
)
from services.tracking.frames import Frame
from services.tracking.trackers import (
    SingleObjectTracker,
    TrackerInitError,
    TrackerKind,
    TrackerModels,
    TrackerUnavailable,
    UnknownTrackerKind,
    create_tracker,
    parse_kind,
)
from shared.contracts.common import ObjectClass
from shared.contracts.tracks import TrackState

logger = logging.getLogger(__name__)

TrackerFactory = Callable[[TrackerKind, TrackerModels], SingleObjectTracker]


class SingleTrackingConfig(BaseModel):
    """How single-object tracks start, are judged lost and are re-acquired."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    min_box_size: float = Field(default=4.0, gt=0, title="Smallest box side accepted at start (pixels)")
    box_tolerance: float = Field(default=1.0, ge=0, title="How far a start box may reach outside (pixels)")
    max_tracks_per_camera: int = Field(default=16, ge=1, title="Most single-object tracks on one camera")
    frame_buffer: int = Field(default=30, ge=1, title="Recent frames kept per camera to start or re-acquire on")
    max_jump: float = Field(default=1.0, gt=0, title="Largest centre move per frame, in box sizes")
    min_jump_px: float = Field(default=20.0, ge=0, title="Centre moves up to this many pixels are plausible")
    max_area_change: float = Field(default=1.8, gt=1, title="Largest box area ratio between two frames")
    min_inside: float = Field(default=0.5, gt=0, le=1, title="Smallest fraction of the box inside the frame")
    min_confidence: float = Field(default=0.3, ge=0, le=1, title="Lowest confidence of scored trackers")
    appearance_every: int = Field(default=5, ge=1, title="Frames between appearance (drift) checks")
    min_appearance: float = Field(default=0.35, ge=0, le=1, title="Appearance similarity below which it drifted")
    reacquire_radius: float = Field(default=3.0, gt=0, title="Re-acquisition search radius, in box sizes")
    reacquire_growth_px: float = Field(default=2.0, ge=0, title="Radius growth per frame lost (pixels)")
    reacquire_similarity: float = Field(default=0.6, ge=0, le=1, title="Appearance similarity to re-acquire")
    reacquire_min_score: float = Field(default=0.3, ge=0, le=1, title="Lowest detection score to re-acquire on")
    lost_timeout_frames: int = Field(default=300, ge=1, title="Frames a lost track waits before it ends")


class StartRefused(ValueError):
    """A start request that was refused; nothing changed. ``reason`` is for the acknowledgement."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class StopRefused(ValueError):
    """A stop request for a track that does not exist (on that camera)."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True, slots=True)
class TrackUpdate:
    """What one frame did to one track."""

    track_id: str
    camera: str
    label: str
    kind: TrackerKind
    frame_key: Hashable
    state: TrackState
    box: Box | None
    confidence: float | None
    reason: str | None = None


@dataclass
class _Track:
    track_id: str
    camera: str
    label: str
    kind: TrackerKind
    tracker: SingleObjectTracker
    box: Box
    reference: np.ndarray | None
    state: TrackState = TrackState.TRACKING
    confidence: float | None = None
    lost_frames: int = 0
    since_check: int = 0

    def report(self, frame_key: Hashable, reason: str | None = None) -> TrackUpdate:
        tracking = self.state is not TrackState.LOST and self.state is not TrackState.STOPPED
        return TrackUpdate(
            track_id=self.track_id,
            camera=self.camera,
            label=self.label,
            kind=self.kind,
            frame_key=frame_key,
            state=self.state,
            box=self.box if tracking else None,
            confidence=self.confidence if tracking else None,
            reason=reason,
        )


@dataclass
class _Camera:
    frames: deque[Frame]
    tracks: dict[str, _Track] = field(default_factory=dict)

    def push(self, frame: Frame) -> None:
        if self.frames:
            self.frames[-1].release()
        self.frames.append(frame)

    def find(self, key: Hashable | None) -> Frame | None:
        if key is None:
            return self.frames[-1] if self.frames else None
        return next((f for f in reversed(self.frames) if f.key == key), None)

    def after(self, key: Hashable) -> list[Frame]:
        keys = [f.key for f in self.frames]
        return list(self.frames)[keys.index(key) + 1 :]


class SingleTracking:
    """All single-object tracks of the cameras this instance serves."""

    def __init__(
        self,
        config: SingleTrackingConfig | None = None,
        models: TrackerModels | None = None,
        factory: TrackerFactory = create_tracker,
    ) -> None:
        self.config = config or SingleTrackingConfig()
        self.models = models or TrackerModels()
        self._factory = factory
        self._cameras: dict[str, _Camera] = {}

    # --- commands ---------------------------------------------------------------------------------

    def start(
        self,
        *,
        camera: str,
        box: Sequence[float],
        kind: str,
        label: str,
        frame_key: Hashable | None = None,
        track_id: str | None = None,
    ) -> TrackUpdate:
        """Start tracking ``box`` drawn on frame ``frame_key`` (the latest when None) of ``camera``.

        Raises :class:`StartRefused` with the reason, changing nothing, when the request is not valid.
        """
        cam = self._cameras.get(camera)
        if cam is None or not cam.frames:
            raise StartRefused(f"unknown camera {camera!r}: no frame has been received from it")
        if not isinstance(label, str) or not label.strip():
            raise StartRefused("a track needs a non-empty object label")
        if track_id is not None and self._find(track_id) is not None:
            raise StartRefused(f"track id {track_id!r} is already in use")
        if len(cam.tracks) >= self.config.max_tracks_per_camera:
            raise StartRefused(f"camera {camera!r} already has {len(cam.tracks)} tracks, the most allowed")
        try:
            tracker_kind = parse_kind(kind)
        except UnknownTrackerKind as exc:
            raise StartRefused(str(exc)) from exc
        frame = cam.find(frame_key)
        if frame is None:
            raise StartRefused(f"frame {frame_key!r} of camera {camera!r} is not among the recent frames")
        try:
            start_box = validate_box(
                box, frame.width, frame.height, self.config.min_box_size, self.config.box_tolerance
            )
        except InvalidBox as exc:
            raise StartRefused(str(exc)) from exc
        try:
            tracker = self._factory(tracker_kind, self.models)
            tracker.init(frame.image, start_box)
        except (TrackerUnavailable, TrackerInitError, cv2.error) as exc:
            raise StartRefused(f"{tracker_kind.value} tracker could not start: {exc}") from exc
        track = _Track(
            track_id=track_id or uuid.uuid4().hex,
            camera=camera,
            label=label.strip(),
            kind=tracker_kind,
            tracker=tracker,
            box=start_box,
            reference=appearance.histogram(frame.image, start_box),
        )
        update = self._catch_up(track, frame.key, cam) or track.report(frame.key)
        if update.state is TrackState.TRACKING:
            update = dataclasses.replace(update, state=TrackState.STARTED)
        cam.tracks[track.track_id] = track
        logger.info("track %s started on %s (%s, %s)", track.track_id, camera, tracker_kind.value, track.label)
        return update

    def stop(self, track_id: str, camera: str | None = None) -> TrackUpdate:
        """End a track; raises :class:`StopRefused` when there is no such track (on ``camera``)."""
        track = self._find(track_id)
        if track is None or (camera is not None and track.camera != camera):
            where = f" on camera {camera!r}" if camera is not None else ""
            raise StopRefused(f"no track {track_id!r}{where}")
        cam = self._cameras[track.camera]
        del cam.tracks[track_id]
        track.state = TrackState.STOPPED
        latest = cam.find(None)
        logger.info("track %s stopped", track_id)
        return track.report(latest.key if latest else None, "stopped")

    # --- per frame ----------------------------------------------------------------------------------

    def process_frame(self, camera: str, frame: Frame) -> list[TrackUpdate]:
        """Keep ``frame`` as the camera's latest and move every track of the camera onto it."""
        cam = self._cameras.get(camera)
        if cam is None:
            cam = self._cameras[camera] = _Camera(frames=deque(maxlen=self.config.frame_buffer))
        cam.push(frame)
        if not cam.tracks:
            return []
        updates = [self._step(track, frame) for track in list(cam.tracks.values())]
        for update in updates:
            if update.state is TrackState.STOPPED:
                del cam.tracks[update.track_id]
        return updates

    def reacquire(self, camera: str, frame_key: Hashable, detections: Sequence[ScoredBox]) -> list[TrackUpdate]:
        """Try to pick up each lost track of ``camera`` again from detections made on frame ``frame_key``."""
        cam = self._cameras.get(camera)
        lost = [t for t in cam.tracks.values() if t.state is TrackState.LOST] if cam else []
        frame = cam.find(frame_key) if cam else None
        if cam is None or frame is None or not lost:
            return []
        free = list(detections)
        updates = []
        for track in lost:
            found = self._match(track, frame, free)
            if found is None:
                continue
            try:
                tracker = self._factory(track.kind, self.models)
                tracker.init(frame.image, found.box)
            except (TrackerUnavailable, TrackerInitError, cv2.error) as exc:
                logger.warning("track %s could not restart its tracker: %s", track.track_id, exc)
                continue
            free.remove(found)
            track.tracker, track.box, track.confidence = tracker, found.box, None
            track.state, track.lost_frames, track.since_check = TrackState.TRACKING, 0, 0
            logger.info("track %s re-acquired on %s", track.track_id, camera)
            update = self._catch_up(track, frame.key, cam) or track.report(frame.key)
            if update.state is TrackState.TRACKING:
                updates.append(dataclasses.replace(update, state=TrackState.REACQUIRED))
        return updates

    def tracks(self, camera: str | None = None) -> list[TrackUpdate]:
        """The current state of every track (of ``camera``)."""
        return [
            t.report(self._cameras[t.camera].frames[-1].key)
            for name, cam in self._cameras.items()
            if camera in (None, name)
            for t in cam.tracks.values()
        ]

    def known_cameras(self) -> list[str]:
        """Cameras that have sent at least one frame."""
        return list(self._cameras)

    # --- internals ----------------------------------------------------------------------------------

    def _find(self, track_id: str) -> _Track | None:
        return next((c.tracks[track_id] for c in self._cameras.values() if track_id in c.tracks), None)

    def _catch_up(self, track: _Track, key: Hashable, cam: _Camera) -> TrackUpdate | None:
        """Bring a tracker started on an older frame up to the latest one."""
        update = None
        for later in cam.after(key):
            update = self._step(track, later)
            later.release()
            if track.state is not TrackState.TRACKING:
                break
        return update

    def _step(self, track: _Track, frame: Frame) -> TrackUpdate:
        if track.state is TrackState.LOST:
            track.lost_frames += 1
            if track.lost_frames > self.config.lost_timeout_frames:
                track.state = TrackState.STOPPED
                return track.report(frame.key, f"lost for more than {self.config.lost_timeout_frames} frames")
            return track.report(frame.key, "lost")
        image = frame.image
        ok, box, confidence = track.tracker.update(image)
        reason = self._lost_reason(track, ok, box, confidence, frame)
        if reason is None:
            track.since_check += 1
            if track.since_check >= self.config.appearance_every:
                track.since_check = 0
                similar = appearance.similarity(track.reference, appearance.histogram(image, box))
                if similar < self.config.min_appearance:
                    reason = f"appearance changed (similarity {similar:.2f})"
        if reason is not None:
            track.state, track.lost_frames = TrackState.LOST, 0
            logger.info("track %s lost: %s", track.track_id, reason)
            return track.report(frame.key, reason)
        track.box, track.confidence = box, confidence
        return track.report(frame.key)

    def _lost_reason(self, track: _Track, ok: bool, box: Box, confidence: float | None, frame: Frame) -> str | None:
        cfg = self.config
        if not ok or box[2] <= 0 or box[3] <= 0:
            return "tracker failure"
        if confidence is not None and confidence < cfg.min_confidence:
            return f"confidence {confidence:.2f} below {cfg.min_confidence:.2f}"
        if inside_fraction(box, frame.width, frame.height) < cfg.min_inside:
            return "left the frame"
        limit = max(cfg.min_jump_px, cfg.max_jump * max(track.box[2], track.box[3]))
        jump = center_distance(box, track.box)
        if jump > limit:
            return f"implausible jump of {jump:.0f} px"
        ratio = (box[2] * box[3]) / (track.box[2] * track.box[3])
        if ratio > cfg.max_area_change or ratio < 1.0 / cfg.max_area_change:
            return f"implausible size change (area x{ratio:.2f})"
        return None

    def _match(self, track: _Track, frame: Frame, detections: Sequence[ScoredBox]) -> ScoredBox | None:
        cfg = self.config
        radius = cfg.reacquire_radius * max(track.box[2], track.box[3])
        radius += cfg.reacquire_growth_px * track.lost_frames
        best, best_score = None, -1.0
        for det in detections:
            if track.label not in (ObjectClass.UNKNOWN, det.label) or det.score < cfg.reacquire_min_score:
                continue
            overlap = iou(det.box, track.box)
            if overlap <= 0 and center_distance(det.box, track.box) > radius:
                continue
            similar = appearance.similarity(track.reference, appearance.histogram(frame.image, det.box))
            if similar < cfg.reacquire_similarity:
                continue
            if similar + overlap > best_score:
                best, best_score = det, similar + overlap
        return best
