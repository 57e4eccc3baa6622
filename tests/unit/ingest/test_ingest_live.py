"""The shared live encoder: real H.264 and VP8 packets, keyframes on demand, grey frames, size changes."""

from __future__ import annotations

import av
import numpy as np
import pytest

from services.ingest.assets import LiveConfig
from services.ingest.live import LiveEncoder, to_i420
from tests.unit.ingest.ingest_media import frame_image


def decode_all(codec: str, packets: list[av.Packet]) -> list[np.ndarray]:
    decoder = av.CodecContext.create("h264" if codec == "h264" else "vp8", "r")
    frames = [f for p in packets for f in decoder.decode(p)]
    return [f.to_ndarray(format="bgr24") for f in frames]


@pytest.mark.parametrize("codec", ["h264", "vp8"])
def test_packets_decode_and_keyframes_come_when_asked(codec: str) -> None:
    encoder = LiveEncoder("a/c", LiveConfig(codec=codec, fps=10, keyframe_interval_s=60))
    packets = [p for k in range(6) for p in encoder.encode(frame_image(k), k / 10)]
    assert packets[0].is_keyframe and not any(p.is_keyframe for p in packets[1:])
    encoder.request_keyframe(force=True)
    forced = encoder.encode(frame_image(6), 0.6)
    assert forced and forced[0].is_keyframe
    images = decode_all(codec, packets + forced)
    assert len(images) >= 6 and images[0].shape == (240, 320, 3)
    assert np.abs(images[3].astype(int) - frame_image(3).astype(int)).mean() < 12
    assert encoder.codecs_opened == 1 and encoder.frames_encoded == 7


def test_keyframe_requests_are_rate_limited() -> None:
    encoder = LiveEncoder("a/c", LiveConfig(fps=10, keyframe_interval_s=60))
    encoder.encode(frame_image(0), 0.0)
    encoder.request_keyframe()
    assert encoder.encode(frame_image(1), 0.1)[0].is_keyframe
    encoder.request_keyframe()  # within the minimum gap: ignored
    assert not encoder.encode(frame_image(2), 0.2)[0].is_keyframe


def test_grey_and_odd_sized_frames_and_a_size_change_reopens() -> None:
    grey = np.full((121, 161), 90, np.uint8)
    i420 = to_i420(grey[:120, :160])
    assert i420.shape == (180, 160) and i420[120:].min() == 128
    encoder = LiveEncoder("a/c", LiveConfig(fps=10))
    assert encoder.encode(grey, 0.0)
    assert encoder.encode(frame_image(0), 0.1)[0].is_keyframe
    assert encoder.codecs_opened == 2
