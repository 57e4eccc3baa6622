"""Video sources: files, network streams and V4L2 devices through OpenCV, image folders, and bus-fed frames.

Every source hands out :class:`Grab` objects (the image and its capture time) and raises
:class:`SourceError` when it cannot go on (the camera worker reports it and retries), :class:`SourceEnded`
when a file has played to its end without looping, and :class:`DecodeError` for one bad frame it skipped.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Protocol

import av
import cv2
import numpy as np

from services.ingest.assets import DeviceSource, FileSource, ImagesSource, StreamSource

logger = logging.getLogger(__name__)

IMAGE_SUFFIXES = frozenset({".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp", ".pgm", ".ppm"})
Clock = Callable[[], float]


class SourceError(RuntimeError):
    """The source cannot deliver now (cannot open, lost, timed out); worth retrying."""


class SourceEnded(SourceError):
    """A file or folder played to its end and does not loop."""


class DecodeError(RuntimeError):
    """One frame could not be decoded and was skipped; the source goes on."""


@dataclass(frozen=True, slots=True)
class Grab:
    """A captured image (BGR, or grey for thermal), when it was captured (UTC), and the H.264 access unit it
    was decoded from where a browser can take that as it is (live video relays it instead of encoding)."""

    image: np.ndarray
    capture_time: datetime
    packet: av.Packet | None = None


class VideoSource(Protocol):
    """What a camera worker needs of a source."""

    description: str

    def open(self) -> None:
        """Open (again); raises :class:`SourceError`."""
        ...

    def read(self) -> Grab:
        """The next frame; blocks; raises :class:`SourceError`, :class:`SourceEnded` or :class:`DecodeError`."""
        ...

    def close(self) -> None:
        """Release what the source holds."""
        ...

    def wake(self) -> None:
        """Make a blocked ``read`` return soon (any thread); the worker is stopping."""
        ...


def _to_modality(image: np.ndarray, grey: bool) -> np.ndarray:
    if grey and image.ndim == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if not grey and image.ndim == 2:
        return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    if image.ndim == 3 and image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    return image


class _Pacer:
    """Sleeps so that media time t (s from the start) is reached at wall start + t / rate."""

    def __init__(self, realtime: bool, rate: float = 1.0, clock: Clock = time.monotonic) -> None:
        self.realtime = realtime
        self.rate = rate
        self._clock = clock
        self._origin: float | None = None

    def reset(self) -> None:
        self._origin = None

    def anchor(self, wall_start: datetime) -> None:
        """Media time 0 is the wall-clock time ``wall_start`` (a recording re-timed to now)."""
        self._origin = self._clock() - (datetime.now(UTC) - wall_start).total_seconds()

    def wait(self, media_s: float) -> None:
        if not self.realtime:
            return
        now = self._clock()
        due_s = media_s / self.rate
        if self._origin is None or now - (self._origin + due_s) > 1.0:
            self._origin = now - due_s  # first frame, or fallen behind by more than a second: resync
        delay = self._origin + due_s - now
        if delay > 0:
            time.sleep(delay)


class FileVideo:
    """A video file; capture time = start time + the frame's time stamp in the file.

    A recording re-timed to the wall clock (:meth:`retime`) plays from a start moved by the same shift as
    its telemetry, paced so that each frame goes out at the wall-clock time it is stamped with.
    """

    def __init__(self, cfg: FileSource, path: Path, *, grey: bool = False) -> None:
        self.cfg = cfg
        self.path = path
        self.grey = grey
        self.description = f"file {path}"
        self._cap: cv2.VideoCapture | None = None
        self._pacer = _Pacer(cfg.realtime, cfg.rate)
        self._start: datetime | None = cfg.start_time
        self._retimed = False
        self._loop_offset_s = 0.0
        self._last_media_s = 0.0
        self._fps = 25.0
        self._frames = 0
        self._count = 0

    def open(self) -> None:
        self.close()
        if not self.path.is_file():
            raise SourceError(f"no such file: {self.path}")
        cap = cv2.VideoCapture(str(self.path), cv2.CAP_FFMPEG)
        if not cap.isOpened():
            cap.release()
            raise SourceError(f"cannot open {self.path.name}: not a video FFmpeg can read, or damaged")
        fps = cap.get(cv2.CAP_PROP_FPS)
        self._fps = fps if fps and 0 < fps < 1000 else 25.0
        self._frames = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        self._count = 0
        self._cap = cap
        if self._start is None:
            self._start = datetime.now(UTC)
        self._pacer.reset()
        if self._retimed:
            self._pacer.anchor(self._start)

    def retime(self, shift: timedelta) -> None:
        """Move the recorded start (``start_time``) by ``shift``, and pace frames to the wall clock."""
        if self.cfg.start_time is None:
            raise ValueError("only a recording with a start_time can be re-timed")
        self._start = self.cfg.start_time + shift
        self._retimed = True

    def _media_s(self, cap: cv2.VideoCapture) -> float:
        msec = cap.get(cv2.CAP_PROP_POS_MSEC)
        return msec / 1000.0 if msec and msec > 0 else (self._count - 1) / self._fps

    def read(self) -> Grab:
        cap = self._cap
        if cap is None:
            raise SourceError("not open")
        ok, image = cap.read()
        if not ok or image is None:
            return self._end()
        self._count += 1
        media_s = self._media_s(cap)
        self._last_media_s = media_s
        self._pacer.wait(media_s + self._loop_offset_s)
        assert self._start is not None
        stamp = self._start + timedelta(seconds=media_s + self._timeline_offset())
        return Grab(_to_modality(image, self.grey), stamp)

    def _timeline_offset(self) -> float:
        # A recorded flight (start_time given) replays its own timeline on every loop, so telemetry files
        # stay aligned; a live-like playback goes on in time.
        return 0.0 if self.cfg.start_time is not None else self._loop_offset_s

    def _end(self) -> Grab:
        read = self._count
        if read == 0:
            raise SourceError(f"{self.path.name}: no decodable frame")
        cut = self._frames > 0 and read < self._frames - 1
        if not self.cfg.loop:
            reason = f"decoding stopped at frame {read} of {self._frames}" if cut else "end of file"
            raise SourceEnded(f"{self.path.name}: {reason} (loop is off)")
        if cut:
            logger.warning("%s: decoding stopped at frame %d of %d; looping", self.path.name, read, self._frames)
        self._loop_offset_s += self._last_media_s + 1.0 / self._fps
        self.open()
        return self.read()

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None

    def wake(self) -> None:
        return None  # a file read returns by itself


class CaptureVideo:
    """A live source through OpenCV (RTSP/HTTP stream or V4L2 device); capture time = wall clock at grab."""

    def __init__(self, cfg: StreamSource | DeviceSource, *, grey: bool = False) -> None:
        self.cfg = cfg
        self.grey = grey
        target = cfg.url if isinstance(cfg, StreamSource) else cfg.device
        self.description = f"{cfg.kind} {target}"
        self._cap: cv2.VideoCapture | None = None

    def _open_capture(self) -> cv2.VideoCapture:
        cfg = self.cfg
        if isinstance(cfg, StreamSource):
            params = [
                cv2.CAP_PROP_OPEN_TIMEOUT_MSEC,
                int(cfg.open_timeout_s * 1000),
                cv2.CAP_PROP_READ_TIMEOUT_MSEC,
                int(cfg.read_timeout_s * 1000),
            ]
            return cv2.VideoCapture(cfg.url, cv2.CAP_FFMPEG, params)
        device: int | str = int(cfg.device) if cfg.device.isdigit() else cfg.device
        cap = cv2.VideoCapture(device, cv2.CAP_V4L2)
        for prop, value in ((cv2.CAP_PROP_FRAME_WIDTH, cfg.width), (cv2.CAP_PROP_FRAME_HEIGHT, cfg.height)):
            if value is not None:
                cap.set(prop, value)
        if cfg.fps is not None:
            cap.set(cv2.CAP_PROP_FPS, cfg.fps)
        cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)
        return cap

    def open(self) -> None:
        self.close()
        cap = self._open_capture()
        if not cap.isOpened():
            cap.release()
            raise SourceError(f"cannot open {self.description}")
        self._cap = cap

    def read(self) -> Grab:
        cap = self._cap
        if cap is None:
            raise SourceError("not open")
        if not cap.grab():
            raise SourceError(f"{self.description}: no frame (stream lost or read timed out)")
        stamp = datetime.now(UTC)
        ok, image = cap.retrieve()
        if not ok or image is None:
            raise DecodeError(f"{self.description}: a frame could not be decoded")
        return Grab(_to_modality(image, self.grey), stamp)

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None

    def wake(self) -> None:
        return None  # OpenCV's read returns within the stream's read timeout


class ImageFolder:
    """Images of a folder in sorted name order, played at a fixed rate."""

    def __init__(self, cfg: ImagesSource, folder: Path, *, grey: bool = False) -> None:
        self.cfg = cfg
        self.folder = folder
        self.grey = grey
        self.description = f"images {folder}/{cfg.pattern}"
        self._files: list[Path] = []
        self._index = 0
        self._loops = 0
        self._pacer = _Pacer(cfg.realtime)
        self._start: datetime | None = cfg.start_time

    def open(self) -> None:
        if not self.folder.is_dir():
            raise SourceError(f"no such folder: {self.folder}")
        files = sorted(p for p in self.folder.glob(self.cfg.pattern) if p.suffix.lower() in IMAGE_SUFFIXES)
        if not files:
            raise SourceError(f"no images matching {self.cfg.pattern} in {self.folder}")
        self._files = files
        self._index = 0
        self._loops = 0
        self._pacer.reset()
        if self._start is None:
            self._start = datetime.now(UTC)

    def read(self) -> Grab:
        if not self._files:
            raise SourceError("not open")
        if self._index >= len(self._files):
            if not self.cfg.loop:
                raise SourceEnded(f"{self.folder.name}: last image shown (loop is off)")
            self._index = 0
            self._loops += 1
        i = self._index
        self._index += 1
        path = self._files[i]
        flags = cv2.IMREAD_GRAYSCALE if self.grey else cv2.IMREAD_COLOR
        image = cv2.imread(str(path), flags)
        position = i + (0 if self.cfg.start_time is not None else self._loops * len(self._files))
        media_s = position / self.cfg.fps
        self._pacer.wait((i + self._loops * len(self._files)) / self.cfg.fps)
        if image is None:
            raise DecodeError(f"cannot decode image {path.name}")
        assert self._start is not None
        return Grab(image, self._start + timedelta(seconds=media_s))

    def close(self) -> None:
        self._files = []

    def wake(self) -> None:
        return None  # an image read returns by itself


class PushedFrames:
    """Frames handed in by someone else (the simulator's frames from the bus), newest kept."""

    def __init__(self, description: str, *, timeout_s: float, grey: bool = False) -> None:
        self.description = description
        self.timeout_s = timeout_s
        self.grey = grey
        self._queue: queue.Queue[tuple[bytes, datetime] | None] = queue.Queue(maxsize=1)

    def push(self, jpeg: bytes, capture_time: datetime) -> None:
        """Offer an encoded frame; an older one still waiting is replaced."""
        with contextlib.suppress(queue.Empty):
            self._queue.get_nowait()
        try:
            self._queue.put_nowait((jpeg, capture_time))
        except queue.Full:
            logger.debug("%s: frame replaced while queued", self.description)

    def open(self) -> None:
        return None

    def read(self) -> Grab:
        try:
            item = self._queue.get(timeout=self.timeout_s)
        except queue.Empty as exc:
            raise SourceError(f"{self.description}: no frame for {self.timeout_s:.0f} s") from exc
        if item is None:
            raise SourceError(f"{self.description}: stopped")
        data, stamp = item
        flags = cv2.IMREAD_GRAYSCALE if self.grey else cv2.IMREAD_COLOR
        image = cv2.imdecode(np.frombuffer(data, np.uint8), flags)
        if image is None:
            raise DecodeError(f"{self.description}: a frame could not be decoded")
        return Grab(image, stamp)

    def close(self) -> None:
        return None

    def wake(self) -> None:
        with contextlib.suppress(queue.Empty):
            self._queue.get_nowait()
        with contextlib.suppress(queue.Full):
            self._queue.put_nowait(None)
