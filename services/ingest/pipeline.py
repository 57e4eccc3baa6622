"""One camera end to end: capture -> digital zoom -> live encoder (every frame) and analysis (at its rate)."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from datetime import datetime, timedelta

from services.ingest.analysis import AnalysisPublisher, Captured
from services.ingest.assets import CameraConfig
from services.ingest.camera import CameraWorker, RetryPolicy, StreamStatus
from services.ingest.live import LiveEncoder
from services.ingest.recorder.recorder import CameraRecorder
from services.ingest.sources import Grab, VideoSource
from services.ingest.zoom import apply_digital_zoom, principal_point
from shared.contracts.assets import CameraInfo
from shared.geometry.camera import Intrinsics

logger = logging.getLogger(__name__)

IntrinsicsFor = Callable[[int, int], Intrinsics | None]
OnCapture = Callable[[datetime], None]
REWIND_S = 1.0
"""Capture time going back by more than this (a recording looping) restarts the analysis rate gate."""


class RateGate:
    """Picks frames for analysis at ``rate_hz`` by capture time."""

    def __init__(self, rate_hz: float) -> None:
        self.period = timedelta(seconds=1.0 / rate_hz)
        self._next: datetime | None = None

    def accept(self, t: datetime) -> bool:
        """Whether the frame captured at ``t`` is due."""
        nxt = self._next
        if nxt is not None and (nxt - t).total_seconds() > REWIND_S + self.period.total_seconds():
            nxt = None
        if nxt is not None and t < nxt:
            return False
        self._next = t + self.period if nxt is None or t - nxt >= self.period else nxt + self.period
        return True


class CameraPipeline:
    """Wires a camera's source to its live encoder and analysis publisher, and reports its state."""

    def __init__(
        self,
        asset: str,
        cfg: CameraConfig,
        source: VideoSource,
        *,
        intrinsics: IntrinsicsFor,
        publisher: AnalysisPublisher | None,
        live: LiveEncoder | None,
        on_capture: OnCapture | None = None,
        on_change: Callable[[], None] | None = None,
        nominal_size: tuple[int, int] | None = None,
        recorder: CameraRecorder | None = None,
    ) -> None:
        self.asset = asset
        self.recorder = recorder
        """Records the source's own units (it taps the source; the frames here are not re-encoded)."""
        self.nominal_size = nominal_size
        """Image size before the first frame (the calibration's); the status says 1x1 when unknown."""
        self.cfg = cfg
        self.publisher = publisher
        self.live = live
        self.whep_url: str | None = None
        self.gate = RateGate(cfg.analysis_rate_hz)
        self.size: tuple[int, int] | None = None
        self.last_capture: datetime | None = None
        self._intrinsics = intrinsics
        self._on_capture = on_capture
        self._zoom_lock = threading.Lock()
        self._digital_zoom = 1.0
        self.policy = RetryPolicy(cfg.retry_min_s, cfg.retry_max_s, cfg.give_up_after, cfg.stall_timeout_s)
        self.worker = CameraWorker(f"{asset}/{cfg.name}", source, self.on_grab, self.policy, on_change=on_change)

    @property
    def name(self) -> str:
        """Camera name."""
        return self.cfg.name

    @property
    def digital_zoom(self) -> float:
        """The digital zoom applied to every frame now."""
        with self._zoom_lock:
            return self._digital_zoom

    def set_digital_zoom(self, factor: float) -> float:
        """Set the digital zoom (clamped to [1, max_zoom]); returns the factor applied."""
        value = min(max(factor, 1.0), self.cfg.zoom.max_zoom)
        with self._zoom_lock:
            self._digital_zoom = value
        return value

    def intrinsics(self) -> Intrinsics | None:
        """The zoom-1 camera model at the current image size (None before the first frame or uncalibrated)."""
        if self.size is None:
            return None
        return self._intrinsics(*self.size)

    def on_grab(self, grab: Grab) -> None:
        """Handle one captured frame (capture thread)."""
        image = grab.image
        height, width = image.shape[:2]
        self.size = (width, height)
        self.last_capture = grab.capture_time
        zoom = self.digital_zoom
        if zoom > 1.0:
            cx, cy = principal_point(self._intrinsics(width, height), width, height)
            image = apply_digital_zoom(image, zoom, cx, cy)
        if self.live is not None:
            if grab.packet is not None and zoom == 1.0:
                self.live.relay(grab.packet, time.monotonic())  # the source's own H.264, as the browser takes it
            else:
                self.live.push(image, time.monotonic())
        if self.publisher is not None and self.gate.accept(grab.capture_time):
            self.publisher.queue.put(Captured(image, grab.capture_time, zoom))
        if self._on_capture is not None:
            self._on_capture(grab.capture_time)

    def start(self) -> None:
        """Start the threads of this camera."""
        if self.publisher is not None:
            self.publisher.start()
        if self.live is not None:
            self.live.start()
        if self.recorder is not None:
            self.recorder.start()
        self.worker.start()

    def stop(self) -> None:
        """Stop capture first, then the consumers."""
        self.worker.stop()
        if self.publisher is not None:
            self.publisher.stop()
        if self.live is not None:
            self.live.stop()
        if self.recorder is not None:
            self.recorder.stop()

    def status(self) -> StreamStatus:
        """The stream state now."""
        return self.worker.status()

    def info(self) -> CameraInfo:
        """The camera as the asset status reports it."""
        st = self.status()
        width, height = self.size or self.nominal_size or (1, 1)
        recording, recording_detail = self.recorder.state if self.recorder is not None else (None, None)
        return CameraInfo(
            camera=self.cfg.name,
            modality=self.cfg.modality,
            width=width,
            height=height,
            stream=st.state,
            whep_url=self.whep_url,
            frames_dropped=self.publisher.dropped if self.publisher is not None else 0,
            detail=st.detail,
            recording=recording,
            recording_detail=recording_detail,
        )
