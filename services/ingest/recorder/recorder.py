"""One camera's recorder: units offered from the capture thread, written on the recorder's own thread.

The capture thread only puts each unit in a bounded queue (:meth:`CameraRecorder.offer_video`,
:meth:`~CameraRecorder.offer_klv`); when the queue is full (a slow disk) the unit is dropped, the recording
pauses and starts again at the next keyframe, and live video and analysis never wait. The recorder's thread
cuts segments (:mod:`~services.ingest.recorder.segmenter`), announces each closed or removed one, applies
retention after each segment, and watches the disk: below ``min_free_share`` free, or on a full disk, it stops
(``disk_low``) and looks again every second; another write error stops it (``error``) for :data:`RETRY_S`.
"""

from __future__ import annotations

import errno
import logging
import queue
import threading
import time
from collections.abc import Callable
from datetime import UTC, datetime, timedelta

import av

from services.ingest.assets import RecordingConfig
from services.ingest.recorder.disk import DiskProbe, DiskSpace, disk_space
from services.ingest.recorder.files import CameraFolder, SegmentFile
from services.ingest.recorder.holds import EventHolds
from services.ingest.recorder.retention import RetentionRule, to_remove
from services.ingest.recorder.segmenter import Closed, KlvIn, Opener, Segmenter, VideoIn, open_file
from shared.contracts.recordings import RecordingSegment, RecordingState, SegmentChange

logger = logging.getLogger(__name__)

Announce = Callable[[RecordingSegment], object]
UrlFor = Callable[[str], str | None]
DISK_CHECK_S = 1.0
RETRY_S = 5.0
FULL_RETRY_S = 30.0
"""After a write found the disk full (though the probe saw room: a quota, another writer), wait this long."""
IDLE_S = 5.0
"""No unit this long: the segment in hand is closed (the stream stopped) and the recording pauses."""
RETENTION_EVERY_S = 60.0
WAITING_VIDEO = "waiting for video"
WAITING_KEYFRAME = "waiting for a keyframe with a capture time"
_STOP = object()
Item = VideoIn | KlvIn


class CameraRecorder:
    """Records one camera into ``folder``; the state goes into the camera's status."""

    def __init__(
        self,
        folder: CameraFolder,
        cfg: RecordingConfig,
        *,
        announce: Announce,
        url_for: UrlFor = lambda _relative: None,
        on_change: Callable[[], None] | None = None,
        probe: DiskProbe = disk_space,
        opener: Opener = open_file,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.folder = folder
        self.cfg = cfg
        self.name = f"{folder.asset}/{folder.camera}"
        self.holds = EventHolds(folder.path, cfg.event_margin_s)
        self.segments: list[SegmentFile] = []
        self.written = 0
        self.dropped = 0
        self._announce = announce
        self._url_for = url_for
        self._on_change = on_change
        self._probe = probe
        self._clock = clock
        self._segmenter = Segmenter(folder, cfg.segment_s, opener=opener)
        self._queue: queue.Queue[Item | object] = queue.Queue(maxsize=cfg.queue_units)
        self._gap = threading.Event()
        self._lock = threading.Lock()
        self._state = RecordingState.PAUSED
        self._detail: str | None = WAITING_VIDEO
        self._blocked_until = 0.0
        self._next_disk_check = 0.0
        self._next_retention = 0.0
        self._last_unit = clock()
        self._thread = threading.Thread(target=self._run, name=f"record-{self.name}", daemon=True)

    # --- capture thread -------------------------------------------------------------------------

    def offer_video(self, data: bytes, pts: int, dts: int | None, keyframe: bool, stamp: datetime | None) -> None:
        """Queue an access unit (never blocks; dropped while the disk is behind)."""
        self._offer(VideoIn(data, pts, dts, keyframe, stamp))

    def offer_klv(self, data: bytes, pts: int) -> None:
        """Queue a KLV unit (never blocks)."""
        self._offer(KlvIn(data, pts))

    def _offer(self, item: Item) -> None:
        try:
            self._queue.put_nowait(item)
        except queue.Full:
            self.dropped += 1
            self._gap.set()

    # --- status ---------------------------------------------------------------------------------

    @property
    def state(self) -> tuple[RecordingState, str | None]:
        """What the recorder does now, and why not recording when it is not."""
        with self._lock:
            return self._state, self._detail

    def _set(self, state: RecordingState, detail: str | None) -> None:
        with self._lock:
            changed = (state, detail) != (self._state, self._detail)
            self._state, self._detail = state, detail
        if not changed:
            return
        level = logging.INFO if state in (RecordingState.RECORDING, RecordingState.PAUSED) else logging.WARNING
        logger.log(level, "%s: recording %s%s", self.name, state.value, f": {detail}" if detail else "")
        if self._on_change is not None:
            self._on_change()

    # --- lifecycle ------------------------------------------------------------------------------

    def start(self) -> None:
        """Start the recorder's thread."""
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        """Close the segment in hand (announced) and stop."""
        try:
            self._queue.put(_STOP, timeout=timeout)
        except queue.Full:
            logger.warning("%s: recorder queue full at stop; the open segment is closed as it is", self.name)
        if self._thread.is_alive():
            self._thread.join(timeout)

    def _run(self) -> None:
        self.holds.load()
        self.segments = self.folder.scan()
        for segment in self.segments:
            self._publish(segment, SegmentChange.CLOSED)
        self._retention()
        while True:
            try:
                item = self._queue.get(timeout=0.5)
            except queue.Empty:
                item = None
            if item is _STOP:
                self._finish(self._segmenter.close())
                self._set(RecordingState.PAUSED, "ingest stopped")
                return
            try:
                self._step(item)
            except Exception:  # never let the recorder die: it reports and tries again later
                logger.exception("%s: recorder failed", self.name)
                self._block(RecordingState.ERROR, "the recorder failed; see ingest's log")

    def _step(self, item: object) -> None:
        now = self._clock()
        if now >= self._next_retention:
            self._retention()
        if now >= self._next_disk_check:
            self._next_disk_check = now + DISK_CHECK_S
            self._check_disk()
        if item is None:
            if self._segmenter.recording and now - self._last_unit > IDLE_S:
                self._finish(self._segmenter.close())
                self._set(RecordingState.PAUSED, "no video")
            return
        self._last_unit = now
        if now < self._blocked_until:
            return
        if self._gap.is_set():
            self._gap.clear()
            self._finish(self._segmenter.close())
            self._set(RecordingState.PAUSED, f"the disk is too slow: {self.dropped} units dropped so far")
        try:
            if isinstance(item, VideoIn):
                self._finish(self._segmenter.video(item))
                if self._segmenter.recording:
                    self._set(RecordingState.RECORDING, None)
                elif self.state in ((RecordingState.RECORDING, None), (RecordingState.PAUSED, WAITING_VIDEO)):
                    self._set(RecordingState.PAUSED, WAITING_KEYFRAME)  # a slow disk's detail stays until recording
            elif isinstance(item, KlvIn):
                self._segmenter.klv(item)
            self.written += 1
        except (OSError, av.error.FFmpegError) as exc:
            self._write_failed(exc)

    def _write_failed(self, exc: OSError | av.error.FFmpegError) -> None:
        self._finish(self._segmenter.close())
        if exc.errno in (errno.ENOSPC, errno.EDQUOT):
            self._block(RecordingState.DISK_LOW, f"the disk is full ({exc.strerror or exc})", FULL_RETRY_S)
        else:
            self._block(RecordingState.ERROR, f"cannot write: {exc.strerror or exc}"[:500], RETRY_S)

    def _block(self, state: RecordingState, detail: str, for_s: float = RETRY_S) -> None:
        self._blocked_until = self._clock() + for_s
        self._set(state, detail)

    def _space(self) -> DiskSpace | None:
        try:
            self.folder.path.mkdir(parents=True, exist_ok=True)
            return self._probe(self.folder.path)
        except OSError as exc:
            self._block(RecordingState.ERROR, f"cannot reach the recordings folder: {exc.strerror or exc}")
            return None

    def _check_disk(self) -> None:
        space = self._space()
        if space is None:
            return
        if space.free_share < self.cfg.min_free_share:
            self._retention(space)
            space = self._space() or space
        if space.free_share < self.cfg.min_free_share:
            self._finish(self._segmenter.close())
            detail = f"{space.free_share:.1%} of the disk free, below the floor of {self.cfg.min_free_share:.1%}"
            self._block(RecordingState.DISK_LOW, detail, DISK_CHECK_S)
        elif self.state[0] in (RecordingState.DISK_LOW, RecordingState.ERROR) and self._clock() >= self._blocked_until:
            self._set(RecordingState.PAUSED, WAITING_KEYFRAME)

    # --- segments -------------------------------------------------------------------------------

    def _finish(self, closed: Closed | None) -> None:
        if closed is None:
            return
        self.segments.append(closed.segment)
        self._publish(closed.segment, SegmentChange.CLOSED, closed.frames, closed.klv_units)
        self._next_retention = 0.0  # after every segment

    def _retention(self, space: DiskSpace | None = None) -> None:
        self._next_retention = self._clock() + RETENTION_EVERY_S
        space = space or self._space()
        if space is None:
            return
        now = datetime.now(UTC)
        rule = RetentionRule(self.cfg.keep_days, self.cfg.event_keep_days, int(space.total * self.cfg.disk_share))
        for segment in to_remove(self.segments, rule, now, self.holds.held):
            try:
                segment.path.unlink(missing_ok=True)
            except OSError as exc:
                logger.warning("%s: cannot remove %s: %s", self.name, segment.relative, exc)
                continue
            self.segments.remove(segment)
            self._publish(segment, SegmentChange.REMOVED)
        self.holds.forget_before(now - timedelta(days=self.cfg.event_keep_days))
        try:
            self.holds.save()
        except OSError as exc:
            logger.warning("%s: event holds not saved: %s", self.name, exc)

    def _publish(self, segment: SegmentFile, change: SegmentChange, frames: int = 0, klv: int = 0) -> None:
        message = RecordingSegment(
            id=f"{segment.relative}:{change.value}",
            asset=self.folder.asset,
            camera=self.folder.camera,
            change=change,
            path=segment.relative,
            start=segment.start,
            end=segment.end,
            frames=frames,
            klv_units=klv,
            bytes=segment.bytes,
            url=self._url_for(segment.relative) if change is SegmentChange.CLOSED else None,
            held=self.holds.held(segment.start, segment.end),
        )
        try:
            self._announce(message)
        except Exception:  # a bus that cannot take it now; the next start announces every kept segment again
            logger.exception("%s: segment %s not announced", self.name, segment.relative)
