"""H.264 through PyAV: one encoder configuration for every producer, a damage-tolerant decoder, browser checks.

Every H.264 stream the platform makes (the live encoder of a camera, the simulated UAV's STANAG 4609 video)
is libx264 with the same settings: baseline profile (constrained baseline in practice: x264 uses neither
FMO nor ASO), level 3.1, no B-frames (``zerolatency``), a keyframe at least every ``keyframe_interval_s``,
constant-ish bit rate with a VBV buffer of ``vbv_buffer_s``, and SPS/PPS in front of every keyframe (no
global header), so a viewer that joins late can start at any keyframe. WebRTC browsers take exactly that
(``profile-level-id=42e01f``, packetization-mode 1), which is what :func:`browser_safe` checks of a stream
another encoder made.
"""

from __future__ import annotations

import fractions
import logging
from dataclasses import dataclass

import av
import cv2
import numpy as np

from shared.media.errors import MediaError

logger = logging.getLogger(__name__)

CLOCK_RATE = 90_000
"""MPEG-TS and RTP video clock (ticks a second)."""
TIME_BASE = fractions.Fraction(1, CLOCK_RATE)
NAL_IDR = 5
NAL_SPS = 7
NAL_PPS = 8
BROWSER_PROFILES = frozenset({"Baseline", "Constrained Baseline"})
"""H.264 profiles every WebRTC browser decodes (Firefox's OpenH264 takes no other)."""


@dataclass(frozen=True, slots=True)
class H264Settings:
    """How a stream is encoded."""

    fps: float = 30.0
    bitrate_kbps: int = 2500
    keyframe_interval_s: float = 2.0
    vbv_buffer_s: float = 1.0
    """Rate-control buffer in seconds of the bit rate; smaller keeps keyframes small (less burst, less delay)."""
    threads: int = 1


def configure_encoder(codec: av.VideoCodecContext, width: int, height: int, settings: H264Settings) -> None:
    """Set a libx264 context (not yet open) for ``width`` x ``height`` (even) yuv420p frames, time base 1/90000."""
    codec.width, codec.height = width, height
    codec.pix_fmt = "yuv420p"
    codec.time_base = TIME_BASE
    codec.framerate = fractions.Fraction(round(settings.fps * 1000), 1000)
    codec.bit_rate = settings.bitrate_kbps * 1000
    codec.gop_size = max(1, round(settings.fps * settings.keyframe_interval_s))
    codec.thread_count = settings.threads
    codec.profile = "Baseline"
    buffer_kbit = max(1, round(settings.bitrate_kbps * settings.vbv_buffer_s))
    codec.options = {
        "preset": "ultrafast",
        "tune": "zerolatency",
        "level": "31",
        "forced-idr": "1",
        "maxrate": f"{settings.bitrate_kbps}k",
        "bufsize": f"{buffer_kbit}k",
    }


def open_encoder(width: int, height: int, settings: H264Settings) -> av.VideoCodecContext:
    """An opened libx264 encoder (see :func:`configure_encoder`)."""
    codec = av.CodecContext.create("libx264", "w")
    assert isinstance(codec, av.VideoCodecContext)
    configure_encoder(codec, width, height, settings)
    codec.open()
    return codec


def to_i420(image: np.ndarray) -> np.ndarray:
    """BGR or grey image (even size) as planar YUV 4:2:0, the layout the encoders take."""
    if image.ndim == 2:
        h, w = image.shape
        chroma = np.full((h // 2, w), 128, dtype=np.uint8)
        return np.concatenate([image, chroma])
    return cv2.cvtColor(image, cv2.COLOR_BGR2YUV_I420)


def even_crop(image: np.ndarray) -> np.ndarray:
    """The image cut to even width and height (4:2:0 needs them)."""
    height, width = image.shape[0] & ~1, image.shape[1] & ~1
    if (width, height) != (image.shape[1], image.shape[0]):
        return image[:height, :width]
    return image


def video_frame(image: np.ndarray, pts: int, *, keyframe: bool = False) -> av.VideoFrame:
    """An encoder input frame (yuv420p) of a BGR or grey image at ``pts`` (1/90000 s)."""
    frame = av.VideoFrame.from_ndarray(to_i420(np.ascontiguousarray(even_crop(image))), format="yuv420p")
    frame.pts = pts
    frame.time_base = TIME_BASE
    frame.pict_type = av.video.frame.PictureType.I if keyframe else av.video.frame.PictureType.NONE
    return frame


def nal_types(data: bytes) -> frozenset[int]:
    """The NAL unit types of an Annex B access unit (start codes 00 00 01, with or without a leading 00)."""
    found: set[int] = set()
    pos = data.find(b"\x00\x00\x01")
    while 0 <= pos < len(data) - 3:
        found.add(data[pos + 3] & 0x1F)
        pos = data.find(b"\x00\x00\x01", pos + 3)
    return frozenset(found)


def starts_stream(data: bytes) -> bool:
    """Whether a decoder can start at this access unit: an IDR picture with its SPS and PPS in front."""
    types = nal_types(data)
    return NAL_IDR in types and NAL_SPS in types and NAL_PPS in types


class H264Decoder:
    """Decodes Annex B access units one at a time; a damaged one raises :class:`MediaError`, the next goes on."""

    def __init__(self, threads: int = 1) -> None:
        codec = av.CodecContext.create("h264", "r")
        assert isinstance(codec, av.VideoCodecContext)
        codec.thread_count = threads
        self.codec = codec
        self.frames = 0
        self.errors = 0

    def decode(self, packet: av.Packet) -> list[av.VideoFrame]:
        """The frames this access unit completes (one for streams without B-frames)."""
        try:
            frames = self.codec.decode(packet)
        except (av.error.FFmpegError, ValueError) as exc:
            self.errors += 1
            raise MediaError(f"H.264 access unit could not be decoded: {exc}") from exc
        self.frames += len(frames)
        return [f for f in frames if isinstance(f, av.VideoFrame)]

    @property
    def profile(self) -> str | None:
        """The stream's profile as the SPS says (None before the first SPS)."""
        return self.codec.profile if self.frames else None

    def browser_safe(self) -> bool:
        """Whether the stream decoded so far can go to a WebRTC browser as is: a baseline profile, no
        reordering (B-frames). False before the first frame."""
        return self.frames > 0 and self.codec.profile in BROWSER_PROFILES and not self.codec.has_b_frames
