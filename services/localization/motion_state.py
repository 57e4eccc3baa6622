"""Speed and heading of tracked objects: one constant-velocity Kalman filter per track, plus the paper's
one-second differencing kept alongside, with idle tracks forgotten.

Tracks are keyed by (asset, camera, source, track id): the source keeps a detector's multi-object track ids
apart from the single-object tracker's. A fix at the time of the track's last update (a redelivered input)
changes nothing and gets the same answer again; an older one is not fed to the filter and gets no motion.
"""

from __future__ import annotations

import collections
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from numpy.typing import ArrayLike

from services.localization.config import MotionSettings
from shared.geometry.motion import ConstantVelocityKalman, MotionEstimate, differenced_motion

logger = logging.getLogger(__name__)

TrackKey = tuple[str, str, str, str]


@dataclass(frozen=True)
class Motion:
    """What is known about a track's motion after one fix."""

    speed_mps: float | None
    """Filtered speed, once its error is below the configured bound."""
    heading_deg: float | None
    """Filtered heading from true north, once its error is below the configured bound."""
    estimate: MotionEstimate | None
    """The filter's full state (None for a fix older than the track's last update)."""
    differenced_speed_mps: float | None = None
    """The paper's speed: distance to the fix about one interval earlier over the time between them."""
    differenced_heading_deg: float | None = None
    """The paper's heading of that pair (grid azimuth plus meridian convergence)."""


NO_MOTION = Motion(None, None, None)


@dataclass
class _Track:
    kalman: ConstantVelocityKalman
    last_t: float = -math.inf
    seen_at: float = 0.0
    last: Motion = NO_MOTION
    history: collections.deque[tuple[float, float, float]] = field(default_factory=collections.deque)


class MotionTracker:
    """Per-track motion state, evicting tracks idle for ``idle_s`` and the oldest beyond ``max_tracks``."""

    def __init__(self, settings: MotionSettings, clock: Callable[[], float] = time.monotonic) -> None:
        self.settings = settings
        self._clock = clock
        self._tracks: collections.OrderedDict[TrackKey, _Track] = collections.OrderedDict()
        self._lock = threading.Lock()
        self.counters = {"updates": 0, "repeated": 0, "out_of_order": 0, "evicted": 0}

    def __len__(self) -> int:
        return len(self._tracks)

    def update(self, key: TrackKey, t: float, lat: float, lon: float, h: float, cov_en: ArrayLike) -> Motion:
        """Take one fix (capture time ``t`` in seconds, east-north covariance in m^2) of track ``key``."""
        with self._lock:
            now = self._clock()
            self._evict(now)
            track = self._tracks.get(key)
            if track is None:
                while len(self._tracks) >= self.settings.max_tracks:
                    self._tracks.popitem(last=False)
                    self.counters["evicted"] += 1
                track = self._tracks[key] = _Track(ConstantVelocityKalman(accel_psd=self.settings.accel_psd))
            track.seen_at = now
            self._tracks.move_to_end(key)
            if t == track.last_t:
                self.counters["repeated"] += 1
                return track.last
            if t < track.last_t:
                self.counters["out_of_order"] += 1
                logger.debug("track %s: fix at %.3f is older than its last update %.3f", key, t, track.last_t)
                return NO_MOTION
            estimate = track.kalman.update(t, lat, lon, cov_en, h)
            self.counters["updates"] += 1
            track.last_t = t
            track.last = self._motion(track, estimate, t, lat, lon)
            return track.last

    def forget(self, key: TrackKey) -> None:
        """Drop a track (it was stopped)."""
        with self._lock:
            self._tracks.pop(key, None)

    def _evict(self, now: float) -> None:
        """Forget tracks idle for longer than ``idle_s`` (the least recently seen come first)."""
        tracks = self._tracks
        while tracks:
            key, oldest = next(iter(tracks.items()))
            if now - oldest.seen_at <= self.settings.idle_s:
                break
            del tracks[key]
            self.counters["evicted"] += 1
            logger.debug("forgot idle track %s", key)

    def _motion(self, track: _Track, estimate: MotionEstimate, t: float, lat: float, lon: float) -> Motion:
        s = self.settings
        speed = estimate.speed_mps if estimate.speed_sigma_mps <= s.max_speed_sigma_mps else None
        heading = estimate.heading_deg if estimate.heading_sigma_deg <= s.max_heading_sigma_deg else None
        d_speed, d_heading = self._differenced(track.history, t, lat, lon)
        return Motion(speed, heading, estimate, d_speed, d_heading)

    def _differenced(
        self, history: collections.deque[tuple[float, float, float]], t: float, lat: float, lon: float
    ) -> tuple[float | None, float | None]:
        s = self.settings
        history.append((t, lat, lon))
        while history and history[0][0] < t - s.difference_interval_s - s.difference_tolerance_s:
            history.popleft()
        earlier = min(history, key=lambda item: abs(t - item[0] - s.difference_interval_s))
        if earlier[0] >= t or abs(t - earlier[0] - s.difference_interval_s) > s.difference_tolerance_s:
            return None, None
        pair = differenced_motion(
            [earlier[0], t],
            [earlier[1], lat],
            [earlier[2], lon],
            interval_s=s.difference_interval_s,
            tolerance_s=s.difference_tolerance_s,
        )
        if pair.speed_mps.size == 0:
            return None, None
        return float(pair.speed_mps[0]), float(pair.heading_deg[0])
