"""Live video encoded once per camera and fanned out to every viewer as already-encoded packets.

aiortc encodes per RTCRtpSender when a track yields ``av.VideoFrame`` objects, so N viewers cost N
encoders. A track that yields ``av.Packet`` objects is only packetized by the sender (``Encoder.pack``:
split into RTP payloads, no encoding), so one PyAV encoder per camera (H.264 libx264 ultrafast/zerolatency,
or VP8) feeds a :class:`PacketTrack` per viewer. A viewer starts at a keyframe: joining forces one (rate
limited), and a viewer's Picture Loss Indication asks the shared encoder for one too.
"""

from __future__ import annotations

import asyncio
import fractions
import logging
import threading
import time

import av
import cv2
import numpy as np
from aiortc import MediaStreamTrack
from aiortc.mediastreams import MediaStreamError

from services.ingest.assets import LiveConfig

logger = logging.getLogger(__name__)

CLOCK_RATE = 90_000
TIME_BASE = fractions.Fraction(1, CLOCK_RATE)
MIN_KEYFRAME_GAP_S = 0.25
VIEWER_QUEUE = 30
_CODECS = {"h264": "libx264", "vp8": "libvpx"}


def to_i420(image: np.ndarray) -> np.ndarray:
    """BGR or grey image (even size) as planar YUV 4:2:0, the layout both encoders take."""
    if image.ndim == 2:
        h, w = image.shape
        chroma = np.full((h // 2, w), 128, dtype=np.uint8)
        return np.concatenate([image, chroma])
    return cv2.cvtColor(image, cv2.COLOR_BGR2YUV_I420)


class PacketTrack(MediaStreamTrack):
    """One viewer's video track: encoded packets from the camera's shared encoder, from a keyframe on."""

    kind = "video"

    def __init__(self, encoder: LiveEncoder) -> None:
        super().__init__()
        self._encoder = encoder
        self._queue: asyncio.Queue[av.Packet | None] = asyncio.Queue(maxsize=VIEWER_QUEUE)
        self._need_keyframe = True

    def deliver(self, packet: av.Packet) -> None:
        """Take a packet (on the viewer's event loop); a late viewer skips to the next keyframe."""
        if self.readyState != "live":
            return
        if self._need_keyframe:
            if not packet.is_keyframe:
                return
            self._need_keyframe = False
        if self._queue.full():
            while not self._queue.empty():
                self._queue.get_nowait()
            self._need_keyframe = True
            self._encoder.request_keyframe()
            return
        self._queue.put_nowait(packet)

    async def recv(self) -> av.Packet:
        """The next encoded packet; raises MediaStreamError once the track ended."""
        if self.readyState != "live":
            raise MediaStreamError
        packet = await self._queue.get()
        if packet is None:
            raise MediaStreamError
        return packet

    def stop(self) -> None:
        """End the track and leave the encoder."""
        if self.readyState == "live":
            self._encoder.detach(self)
            try:
                self._queue.put_nowait(None)
            except asyncio.QueueFull:
                self._queue.get_nowait()
                self._queue.put_nowait(None)
        super().stop()


class LiveEncoder:
    """The one encoder of one camera; frames are pushed from the capture thread, latest wins."""

    def __init__(self, name: str, cfg: LiveConfig, *, threads: int = 1) -> None:
        self.name = name
        self.cfg = cfg
        self.threads = threads
        self.codecs_opened = 0
        self.frames_encoded = 0
        self.frames_relayed = 0
        self.keyframes = 0
        self._codec: av.VideoCodecContext | None = None
        self._size: tuple[int, int] | None = None
        self._t0: float | None = None
        self._last_pts = -1
        self._latest: tuple[np.ndarray, float] | None = None
        self._cond = threading.Condition()
        self._viewers: list[tuple[PacketTrack, asyncio.AbstractEventLoop]] = []
        self._force_keyframe = False
        self._last_keyframe_request = -1e9
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"live-{name}", daemon=True)

    # --- frames in ----------------------------------------------------------------------------

    def push(self, image: np.ndarray, t_monotonic: float) -> None:
        """Offer the newest frame (any thread); frames are encoded only while someone watches."""
        with self._cond:
            self._latest = (image, t_monotonic)
            self._cond.notify()

    def relay(self, packet: av.Packet, t_monotonic: float) -> None:
        """Send a source's own H.264 access unit to every viewer as it is (capture thread), re-stamped on this
        encoder's timeline; nothing is encoded. A new viewer waits for the source's next keyframe."""
        with self._cond:
            watched = bool(self._viewers)
        if not watched:
            return  # every unit goes out (a P-frame needs the one before): the source sets the frame rate
        if self._t0 is None:
            self._t0 = t_monotonic
        pts = max(round((t_monotonic - self._t0) * CLOCK_RATE), self._last_pts + 1)
        self._last_pts = pts
        packet.pts = packet.dts = pts
        packet.time_base = TIME_BASE
        self.frames_relayed += 1
        self._fan_out([packet])

    # --- viewers ------------------------------------------------------------------------------

    @property
    def viewers(self) -> int:
        """Viewers attached now."""
        with self._cond:
            return len(self._viewers)

    def attach(self, loop: asyncio.AbstractEventLoop) -> PacketTrack:
        """A new viewer's track (create it on ``loop``); the next frame is a keyframe."""
        track = PacketTrack(self)
        with self._cond:
            self._viewers.append((track, loop))
        self.request_keyframe(force=True)
        return track

    def detach(self, track: PacketTrack) -> None:
        """Remove a viewer."""
        with self._cond:
            self._viewers = [(t, lp) for t, lp in self._viewers if t is not track]

    def request_keyframe(self, force: bool = False) -> None:
        """Ask for a keyframe soon (a viewer joined or lost packets); requests are rate limited."""
        now = time.monotonic()
        with self._cond:
            if force or now - self._last_keyframe_request >= MIN_KEYFRAME_GAP_S:
                self._force_keyframe = True
                self._last_keyframe_request = now

    # --- encoding -----------------------------------------------------------------------------

    def start(self) -> None:
        """Start the encoding thread."""
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        """Stop encoding and end every viewer's track."""
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
            viewers = list(self._viewers)
        for track, loop in viewers:
            if not loop.is_closed():
                loop.call_soon_threadsafe(track.stop)
        if self._thread.is_alive():
            self._thread.join(timeout)

    def _open(self, width: int, height: int) -> av.VideoCodecContext:
        codec = av.CodecContext.create(_CODECS[self.cfg.codec], "w")
        assert isinstance(codec, av.VideoCodecContext)
        codec.width, codec.height = width, height
        codec.pix_fmt = "yuv420p"
        codec.time_base = TIME_BASE
        codec.framerate = fractions.Fraction(round(self.cfg.fps * 1000), 1000)
        codec.bit_rate = self.cfg.bitrate_kbps * 1000
        codec.gop_size = max(1, round(self.cfg.fps * self.cfg.keyframe_interval_s))
        codec.thread_count = self.threads
        if self.cfg.codec == "h264":
            codec.profile = "Baseline"
            codec.options = {
                "preset": "ultrafast",
                "tune": "zerolatency",
                "level": "31",
                "forced-idr": "1",
                "maxrate": f"{self.cfg.bitrate_kbps}k",
                "bufsize": f"{self.cfg.bitrate_kbps}k",
            }
        else:
            codec.options = {"deadline": "realtime", "cpu-used": "8", "lag-in-frames": "0", "error-resilient": "1"}
        codec.open()
        self.codecs_opened += 1
        logger.info("%s: %s encoder opened at %dx%d", self.name, self.cfg.codec, width, height)
        return codec

    def encode(self, image: np.ndarray, t_monotonic: float) -> list[av.Packet]:
        """Encode one frame (resets the encoder when the size changes); returns its packets."""
        height, width = image.shape[0] & ~1, image.shape[1] & ~1
        if (width, height) != (image.shape[1], image.shape[0]):
            image = image[:height, :width]
        if self._codec is None or self._size != (width, height):
            self._codec = self._open(width, height)
            self._size = (width, height)
            self._t0 = t_monotonic
            self._last_pts = -1
        assert self._t0 is not None
        frame = av.VideoFrame.from_ndarray(to_i420(np.ascontiguousarray(image)), format="yuv420p")
        pts = max(round((t_monotonic - self._t0) * CLOCK_RATE), self._last_pts + 1)
        self._last_pts = pts
        frame.pts = pts
        frame.time_base = TIME_BASE
        with self._cond:
            force, self._force_keyframe = self._force_keyframe, False
        frame.pict_type = av.video.frame.PictureType.I if force else av.video.frame.PictureType.NONE
        packets = list(self._codec.encode(frame))
        self.frames_encoded += 1
        self.keyframes += sum(1 for p in packets if p.is_keyframe)
        return packets

    def _fan_out(self, packets: list[av.Packet]) -> None:
        with self._cond:
            viewers = list(self._viewers)
        for packet in packets:
            for track, loop in viewers:
                if not loop.is_closed():
                    loop.call_soon_threadsafe(track.deliver, packet)

    def _next_frame(self) -> tuple[np.ndarray, float] | None:
        with self._cond:
            if self._latest is None and not self._stop.is_set():
                self._cond.wait(0.5)
            item, self._latest = self._latest, None
            watched = bool(self._viewers)
        return item if watched else None

    def _run(self) -> None:
        min_gap = 1.0 / self.cfg.fps
        last_t = -1e9
        while not self._stop.is_set():
            item = self._next_frame()
            if item is None:
                continue
            image, t = item
            if t - last_t < min_gap * 0.9:
                continue
            last_t = t
            try:
                packets = self.encode(image, t)
            except (av.error.FFmpegError, ValueError):
                logger.exception("%s: encoding failed; reopening the encoder", self.name)
                self._codec = None
                continue
            self._fan_out(packets)
