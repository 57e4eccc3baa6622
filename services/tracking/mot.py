"""Multi-object tracking of detections in the ByteTrack manner, with camera ego-motion compensation.

Per frame: predict every track with its Kalman filter, move the predictions by the camera's motion, match
high-score detections to confirmed and lost tracks by IoU (Hungarian), then low-score detections to the
confirmed tracks left, then the remaining high-score detections to tentative tracks; unmatched high-score
detections start tentative tracks, which get an id once confirmed.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.optimize import linear_sum_assignment

from services.tracking import identity
from services.tracking.boxes import Box, ScoredBox, iou_matrix
from services.tracking.egomotion import EgoMotion, EgoMotionConfig
from services.tracking.kalman import BoxKalman

logger = logging.getLogger(__name__)


class MotConfig(BaseModel):
    """Thresholds of the multi-object tracker."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    high_score: float = Field(default=0.5, ge=0, le=1, title="Detections at or above are high-score")
    low_score: float = Field(default=0.1, ge=0, le=1, title="Detections below are ignored")
    new_track_score: float = Field(default=0.6, ge=0, le=1, title="Lowest score that starts a track")
    match_iou: float = Field(default=0.2, ge=0, le=1, title="Least IoU (times score) in the first pass")
    low_match_iou: float = Field(default=0.5, ge=0, le=1, title="Least IoU in the low-score pass")
    tentative_match_iou: float = Field(default=0.3, ge=0, le=1, title="Least IoU to keep a tentative track")
    match_buffer: float = Field(default=0.3, ge=0, le=2, title="Boxes grown by this share of their size to match")
    fuse_score: bool = Field(default=True, title="Weigh first-pass IoU by the detection score")
    same_label: bool = Field(default=True, title="Only associate detections of the track's label")
    confirm_hits: int = Field(
        default=2, ge=1, title="Minimum age: matched frames before a track is confirmed (gets an id, becomes an object)"
    )
    max_lost_frames: int = Field(default=30, ge=0, title="Frames a lost track is kept for re-finding")
    max_gap_frames: int = Field(
        default=8, ge=1, title="Most camera frames one gap between detected frames counts for (the detector skipped)"
    )
    position_noise: float = Field(default=0.05, gt=0, title="Kalman position noise, in box sizes")
    velocity_noise: float = Field(default=0.00625, gt=0, title="Kalman velocity noise, in box sizes per frame")
    ego_motion: EgoMotionConfig = Field(default_factory=EgoMotionConfig, title="Camera motion compensation")


class MotState(StrEnum):
    """Life stage of a multi-object track."""

    TENTATIVE = "tentative"
    CONFIRMED = "confirmed"
    LOST = "lost"


@dataclass(eq=False)
class MotTrack:
    """One multi-object track; ``track_id`` is 0 until it is confirmed."""

    kalman: BoxKalman
    label: str
    score: float
    state: MotState = MotState.TENTATIVE
    track_id: int = 0
    hits: int = 1
    lost_frames: int = 0

    @property
    def box(self) -> Box:
        """The filtered box."""
        return self.kalman.box


class ByteTracker:
    """Tracks of one camera."""

    def __init__(self, config: MotConfig | None = None) -> None:
        self.config = config or MotConfig()
        self._tracks: list[MotTrack] = []
        self._next_id = 1
        self._ego = EgoMotion(self.config.ego_motion)
        self.last_motion = np.eye(2, 3)

    @property
    def tracks(self) -> list[MotTrack]:
        """Every live track, tentative and lost included."""
        return list(self._tracks)

    def update(
        self, detections: Sequence[ScoredBox], image: np.ndarray | None = None, frames: int = 1
    ) -> list[int | None]:
        """Associate one frame's detections; returns each detection's track id (None while tentative).

        ``image`` is the frame the detections were made on; with it the camera's motion is compensated.
        ``frames`` is how many camera frames passed since the last detected one (more than 1 when the detector
        skipped frames, as it does under load): the tracks are predicted that far, a lost track ages by as many
        frames, and the boxes are grown for matching in step with how far a target may have gone meanwhile
        (a tentative track has no velocity yet, so its growth is linear in the gap).
        """
        cfg = self.config
        steps = max(1, min(frames, cfg.max_gap_frames))
        if image is not None and cfg.ego_motion.enabled:
            self.last_motion = self._ego.estimate(image, [d.box for d in detections])
        else:
            self.last_motion = np.eye(2, 3)
        for track in self._tracks:
            for _ in range(steps):
                track.kalman.predict(freeze_size=track.state is MotState.LOST)
            track.kalman.warp(self.last_motion)

        ids: list[int | None] = [None] * len(detections)
        high = [i for i, d in enumerate(detections) if d.score >= cfg.high_score]
        low = [i for i, d in enumerate(detections) if cfg.low_score <= d.score < cfg.high_score]
        active = [t for t in self._tracks if t.state is not MotState.TENTATIVE]
        tentative = [t for t in self._tracks if t.state is MotState.TENTATIVE]

        moving = cfg.match_buffer * float(np.sqrt(steps))
        pairs, left_tracks, left_high = self._associate(active, detections, high, cfg.match_iou, cfg.fuse_score, moving)
        self._apply(pairs, detections, ids)
        confirmed_left = [t for t in left_tracks if t.state is MotState.CONFIRMED]
        pairs, still_left, _ = self._associate(confirmed_left, detections, low, cfg.low_match_iou, False, moving)
        self._apply(pairs, detections, ids)
        for track in still_left:
            track.state = MotState.LOST
        for track in left_tracks:
            if track.state is MotState.LOST:
                track.lost_frames += steps

        pairs, dropped, left_high = self._associate(
            tentative, detections, left_high, cfg.tentative_match_iou, False, cfg.match_buffer * steps
        )
        self._apply(pairs, detections, ids)
        for i in left_high:
            if detections[i].score >= cfg.new_track_score:
                self._birth(detections[i], ids, i)

        gone = set(dropped)
        self._tracks = [
            t
            for t in self._tracks
            if t not in gone and not (t.state is MotState.LOST and t.lost_frames > cfg.max_lost_frames)
        ]
        return ids

    def _associate(
        self,
        tracks: list[MotTrack],
        detections: Sequence[ScoredBox],
        candidates: list[int],
        min_similarity: float,
        fuse_score: bool,
        buffer: float,
    ) -> tuple[list[tuple[MotTrack, int]], list[MotTrack], list[int]]:
        """Hungarian matching on IoU of boxes grown by ``buffer``; returns the pairs, tracks left, detections left."""
        if not tracks or not candidates:
            return [], list(tracks), list(candidates)
        sim = iou_matrix(
            _grow(np.array([t.box for t in tracks]), buffer),
            _grow(np.array([detections[i].box for i in candidates]), buffer),
        )
        if fuse_score:
            sim = sim * np.array([detections[i].score for i in candidates])[None, :]
        if self.config.same_label:
            labels = np.array([detections[i].label for i in candidates])
            sim = np.where(np.array([t.label for t in tracks])[:, None] == labels[None, :], sim, 0.0)
        rows, cols = linear_sum_assignment(1.0 - sim)
        pairs = [(tracks[r], candidates[c]) for r, c in zip(rows, cols, strict=True) if sim[r, c] >= min_similarity]
        used_tracks = {t for t, _ in pairs}
        used_dets = {i for _, i in pairs}
        return (
            pairs,
            [t for t in tracks if t not in used_tracks],
            [i for i in candidates if i not in used_dets],
        )

    def _apply(self, pairs: list[tuple[MotTrack, int]], detections: Sequence[ScoredBox], ids: list[int | None]) -> None:
        for track, i in pairs:
            det = detections[i]
            track.kalman.update(det.box)
            track.score, track.hits, track.lost_frames = det.score, track.hits + 1, 0
            if track.state is MotState.LOST:
                track.state = MotState.CONFIRMED
            elif track.state is MotState.TENTATIVE and track.hits >= self.config.confirm_hits:
                self._confirm(track)
            ids[i] = track.track_id or None

    def _birth(self, det: ScoredBox, ids: list[int | None], index: int) -> None:
        cfg = self.config
        track = MotTrack(BoxKalman(det.box, cfg.position_noise, cfg.velocity_noise), det.label, det.score)
        if cfg.confirm_hits <= 1:
            self._confirm(track)
            ids[index] = track.track_id
        self._tracks.append(track)

    def _confirm(self, track: MotTrack) -> None:
        track.state, track.track_id = MotState.CONFIRMED, self._next_id
        self._next_id += 1


def _grow(boxes: np.ndarray, share: float) -> np.ndarray:
    """Boxes (x, y, w, h) grown by ``share`` of their size on every side (buffered IoU for small, fast targets)."""
    if share <= 0:
        return boxes
    out = boxes.astype(np.float64).copy()
    out[:, :2] -= share * out[:, 2:]
    out[:, 2:] *= 1.0 + 2.0 * share
    return out


class MultiObjectTracking:
    """One :class:`ByteTracker` per camera: the state is per camera, so cameras can be spread over instances.

    Each camera's tracker names its confirmed tracks with the camera's scope and an epoch of its own start
    (:mod:`services.tracking.identity`), so no other camera, restart or instance gives out the same id.
    """

    def __init__(self, config: MotConfig | None = None) -> None:
        self.config = config or MotConfig()
        self._cameras: dict[str, tuple[ByteTracker, str]] = {}

    def update(
        self, camera: str, detections: Sequence[ScoredBox], image: np.ndarray | None = None, frames: int = 1
    ) -> list[str | None]:
        """Track ids for one frame's detections of ``camera`` (``asset/camera``); None while unconfirmed.

        ``frames``: camera frames since the camera's last detected frame (see :meth:`ByteTracker.update`).
        """
        entry = self._cameras.get(camera)
        if entry is None:
            asset, _, name = camera.partition("/")
            entry = self._cameras[camera] = (
                ByteTracker(self.config),
                identity.scope(asset, name, identity.new_epoch()),
            )
            logger.info("%s: multi-object track ids %s-m<n>", camera, entry[1])
        tracker, prefix = entry
        ids = tracker.update(detections, image, frames)
        return [None if n is None else identity.track_id(prefix, n) for n in ids]

    def forget(self, camera: str) -> None:
        """Drop a camera's tracks (it went offline or moved to another instance); its next ids get a new epoch."""
        self._cameras.pop(camera, None)
