"""Detections and track updates to localized objects: anchor pixel, ground fix, error estimate, UTM, motion.

One frame's boxes are localized together (one pose, one vectorized ray cast with first-order error
propagation). Each output's id is a hash of (input message id, box index), so a redelivered input gives
the same ids and storing it twice changes nothing.
"""

from __future__ import annotations

import hashlib
import logging
import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from services.localization.anchors import anchor_pixels
from services.localization.cameras import CameraModels
from services.localization.config import ErrorSigmas, LocalizationSettings
from services.localization.motion_state import Motion, MotionTracker, TrackKey
from services.localization.poses import camera_pose, has_pose, velocity_ned
from services.localization.surfaces import Grounds
from shared.contracts.common import AltitudeReference, BBox, GeoPosition, ObjectClass, Pose, UtmPosition
from shared.contracts.detections import Detections
from shared.contracts.frames import FrameRef, PoseQuality
from shared.contracts.localization import FixSource, LocalizedObject, Uncertainty
from shared.contracts.tracks import TrackState, TrackUpdate
from shared.geometry.camera import Intrinsics
from shared.geometry.geodesy import to_utm
from shared.geometry.projection import CameraPose
from shared.geometry.surface import Surface
from shared.geometry.uncertainty import ErrorModel, FixUncertainty, ce90_from_cov2, error_ellipse, localize

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

MAX_SPEED_MPS = 200.0
"""The contract's largest speed; faster filtered speeds (a diverged track) are not published."""
UNDEFINED_ERROR = "error_undefined"
"""Refusal of a fix whose perturbed rays miss the ground: its error cannot be stated."""


@dataclass(frozen=True)
class Target:
    """One box of a frame to localize."""

    index: int
    box: BBox
    label: ObjectClass
    score: float
    object_id: str
    track: TrackKey | None


@dataclass
class Outcome:
    """What one input message gave: the localized objects and why the other boxes got none."""

    objects: list[LocalizedObject] = field(default_factory=list)
    refused: Counter[str] = field(default_factory=Counter)
    no_pose: bool = False
    motions: list[Motion | None] = field(default_factory=list)
    """Per published object: its track's motion (None for untracked detections)."""


def output_id(input_id: str, index: int) -> str:
    """The localized object's id: stable per (input message, box index)."""
    return hashlib.sha1(f"localized/{input_id}/{index}".encode()).hexdigest()[:32]


def detection_object_id(detections_id: str, index: int) -> str:
    """Object id of an untracked detection: ``{detections id}:{index}`` (hashed if that is over 128 chars)."""
    plain = f"{detections_id}:{index}"
    return plain if len(plain) <= 128 else hashlib.sha1(plain.encode()).hexdigest()


class FixBuilder:
    """Turns input messages into localized objects."""

    def __init__(
        self, settings: LocalizationSettings, cameras: CameraModels, grounds: Grounds, motion: MotionTracker
    ) -> None:
        self.settings = settings
        self.cameras = cameras
        self.grounds = grounds
        self.motion = motion

    def from_detections(self, message: Detections) -> Outcome:
        """Localize every detection of a frame (tracked ones also update their track's motion)."""
        frame = message.frame
        targets = [
            Target(
                index=i,
                box=d.box,
                label=d.label,
                score=d.score,
                object_id=d.track_id or detection_object_id(message.id, i),
                track=None if d.track_id is None else (frame.asset, frame.camera, FixSource.DETECTION, d.track_id),
            )
            for i, d in enumerate(message.detections)
        ]
        return self._localize(frame, targets, FixSource.DETECTION, message.id)

    def from_track(self, message: TrackUpdate) -> Outcome:
        """Localize a single-object track's box; a stopped track's motion state is dropped."""
        frame = message.frame
        key: TrackKey = (frame.asset, frame.camera, FixSource.TRACK, message.track_id)
        if message.state is TrackState.STOPPED:
            self.motion.forget(key)
        if message.box is None:
            return Outcome()
        score = 1.0 if message.confidence is None else message.confidence
        target = Target(0, message.box, message.label, score, message.track_id, key)
        return self._localize(frame, [target], FixSource.TRACK, message.id)

    def _localize(self, frame: FrameRef, targets: list[Target], source: FixSource, input_id: str) -> Outcome:
        """Raises ``UnknownCamera``, ``UnusablePose`` or ``NoGround`` when the whole frame cannot be localized."""
        if not targets:
            return Outcome()
        if not has_pose(frame):
            return Outcome(no_pose=True)
        assert frame.pose is not None  # has_pose
        pose = camera_pose(frame, self.settings)
        intrinsics = self.cameras.intrinsics(frame)
        surface, sigma_surface = self.grounds.surface(frame.asset, frame.camera)
        model = self._error_model(frame, frame.pose, sigma_surface)
        anchors = [self.settings.anchors[t.label] for t in targets]
        boxes = np.array([[t.box.x1, t.box.y1, t.box.x2, t.box.y2] for t in targets])
        pixels = anchor_pixels(boxes, anchors, pose, intrinsics, surface, self.settings.max_range_m)
        fix, errors = localize(pose, intrinsics, pixels, surface, model, self.settings.max_range_m)
        outcome = Outcome()
        reasons = fix.reason_names()
        keep = []
        for j in range(len(targets)):
            if not fix.valid[j]:
                outcome.refused[reasons[j]] += 1
            elif not errors.defined[j]:
                outcome.refused[UNDEFINED_ERROR] += 1
            else:
                keep.append(j)
        if not keep:
            return outcome
        idx = np.array(keep)
        extent = np.array([anchors[j].extent_sigma_m for j in keep])
        cov_en = errors.cov_enu[idx, :2, :2] + (extent**2)[:, None, None] * np.eye(2)
        uncertainty = _uncertainties(cov_en, errors, idx)
        tracked = [targets[j].track is not None for j in keep]
        noise_en = self._track_noise(frame, pose, surface, intrinsics, pixels[idx], tracked, cov_en)
        utm = to_utm(fix.lat[idx], fix.lon[idx])
        t = frame.capture_time.timestamp()
        for k, j in enumerate(keep):
            target = targets[j]
            lat, lon, h = float(fix.lat[j]), float(fix.lon[j]), float(fix.h[j])
            motion = None if target.track is None else self.motion.update(target.track, t, lat, lon, h, noise_en[k])
            zone, north = int(utm.zone_number[k]), bool(utm.north[k])
            outcome.objects.append(
                LocalizedObject(
                    id=output_id(input_id, target.index),
                    source=source,
                    object_id=target.object_id,
                    tracked=target.track is not None,
                    asset=frame.asset,
                    camera=frame.camera,
                    frame_seq=frame.seq,
                    capture_time=frame.capture_time,
                    label=target.label,
                    score=target.score,
                    box=target.box,
                    position=GeoPosition(lat=lat, lon=lon, alt_m=h, alt_ref=AltitudeReference.ELLIPSOID),
                    utm=UtmPosition(
                        zone=zone,
                        hemisphere="N" if north else "S",
                        easting=float(utm.easting[k]),
                        northing=float(utm.northing[k]),
                        epsg=(32600 if north else 32700) + zone,
                    ),
                    uncertainty=uncertainty[k],
                    speed_mps=_speed(motion),
                    heading_deg=_heading(motion),
                )
            )
            outcome.motions.append(motion)
        return outcome

    def _track_noise(
        self,
        frame: FrameRef,
        camera: CameraPose,
        surface: Surface,
        intrinsics: Intrinsics,
        pixels: FloatArray,
        tracked: list[bool],
        cov_en: FloatArray,
    ) -> FloatArray:
        """East-north covariance (N, 2, 2) of each fix's frame-to-frame noise: what a track filter smooths.

        The slowly wandering part of the pose errors moves a whole track and does not enter its speed; only
        the white part (``jitter``) does. Where that cannot be stated, the fix's full covariance ``cov_en``.
        """
        out = cov_en.copy()
        mask = np.array(tracked, dtype=bool)
        if not mask.any():
            return out
        assert frame.pose is not None
        model = _model(self.settings.jitter_for(frame.asset, frame.camera), frame, frame.pose, 0.0)
        _, noise = localize(camera, intrinsics, pixels[mask], surface, model, self.settings.max_range_m)
        rows = np.flatnonzero(mask)[noise.defined]
        out[rows] = noise.cov_enu[noise.defined, :2, :2]
        return out

    def _error_model(self, frame: FrameRef, pose: Pose, sigma_surface_m: float) -> ErrorModel:
        return _model(self.settings.errors_for(frame.asset, frame.camera), frame, pose, sigma_surface_m)


def _model(sigmas: ErrorSigmas, frame: FrameRef, pose: Pose, sigma_surface_m: float) -> ErrorModel:
    """The geometry library's error model of a frame from configured sigmas."""
    timing = sigmas.timing_s
    if frame.pose_quality is PoseQuality.EXTRAPOLATED and frame.pose_age_s is not None:
        timing = math.hypot(timing, frame.pose_age_s)  # an extrapolated pose is as uncertain as its age
    return ErrorModel(
        sigma_horizontal_m=sigmas.gnss_horizontal_m,
        sigma_vertical_m=sigmas.gnss_vertical_m,
        sigma_tilt_deg=sigmas.attitude_tilt_deg,
        sigma_heading_deg=sigmas.attitude_heading_deg,
        sigma_pixel=sigmas.pixel_px,
        sigma_time_s=timing,
        sigma_surface_m=sigma_surface_m,
        velocity_ned_mps=velocity_ned(pose),
    )


def _uncertainties(cov_en: FloatArray, errors: FixUncertainty, idx: NDArray[np.int64]) -> list[Uncertainty]:
    """Contract error estimates: CE90 and LE90, and the 1-sigma ellipse (the contract's, not the 90% one)."""
    ce90 = ce90_from_cov2(cov_en)
    _, _, azimuth = error_ellipse(cov_en)
    lam = np.linalg.eigvalsh(cov_en)
    major = np.sqrt(np.maximum(lam[:, 1], 0.0))
    minor = np.sqrt(np.maximum(lam[:, 0], 0.0))
    return [
        Uncertainty(
            ce90_m=float(ce90[k]),
            le90_m=float(errors.le90_m[j]),
            ellipse_major_m=float(major[k]),
            ellipse_minor_m=float(minor[k]),
            ellipse_azimuth_deg=float(azimuth[k]),
        )
        for k, j in enumerate(idx)
    ]


def _speed(motion: Motion | None) -> float | None:
    if motion is None or motion.speed_mps is None or motion.speed_mps > MAX_SPEED_MPS:
        return None
    return motion.speed_mps


def _heading(motion: Motion | None) -> float | None:
    if motion is None or motion.heading_deg is None:
        return None
    heading = motion.heading_deg % 360.0
    return 0.0 if heading >= 360.0 else heading
