"""Recording cost: CPU seconds per second of 720p H.264 video recorded (remuxed with its KLV; goal <= 0.02).

A 1280x720 H.264 stream at 30 fps and 2.5 Mbit/s with one ST 0601 KLV packet a frame (the demo UAV's
arrangement) is made first and demuxed into units, outside the measurement. Then the units are offered to a
camera recorder (``services.ingest.recorder``) as the capture thread does, as fast as it takes them, and the
recorder writes its 10 s segments into a temporary folder on this machine's disk. ``record_cpu_s`` is the
process's CPU time from the first offer until the recorder has closed its last segment (the offers and the
recorder's thread together); ``record_cpu_share_per_camera`` is that over the seconds of video recorded: the
share of one core a camera's recording takes. ``offer_us_p99``: the capture thread's cost of one offer.
There is no replay in the workstation yet, so no ``seek_ms_p95``.

Run: .venv/bin/python -m bench.recording            (60 s of video)
     .venv/bin/python -m bench.recording --quick    (10 s of video)
"""

from __future__ import annotations

import argparse
import io
import json
import logging
import sys
import tempfile
import time
from datetime import UTC, datetime, timedelta
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from services.ingest.assets import RecordingConfig  # noqa: E402
from services.ingest.recorder.files import CameraFolder  # noqa: E402
from services.ingest.recorder.recorder import CameraRecorder  # noqa: E402
from shared.contracts.recordings import RecordingSegment, SegmentChange  # noqa: E402
from shared.media.h264 import CLOCK_RATE, H264Settings, starts_stream  # noqa: E402
from shared.media.mpegts import START_PTS, KlvUnit, TsReader, TsWriter  # noqa: E402
from shared.protocols.sample import to_unix_us  # noqa: E402
from shared.protocols.st0601 import UasLocalSet, encode_local_set  # noqa: E402

KEYS = (
    "quick",
    "video_s",
    "width",
    "height",
    "fps",
    "bitrate_kbps",
    "segments",
    "recorded_mb",
    "record_cpu_s",
    "record_cpu_share_per_camera",
    "goal_share",
    "offer_us_p99",
)
WIDTH, HEIGHT, FPS, BITRATE = 1280, 720, 30.0, 2500
GOAL = 0.02


def make_stream(seconds: float, t0: datetime) -> bytes:
    """720p H.264 + KLV in MPEG-TS: a moving scene with texture, so the encoder spends its bit rate."""
    out = io.BytesIO()
    writer = TsWriter(out, (WIDTH, HEIGHT), H264Settings(fps=FPS, bitrate_kbps=BITRATE, keyframe_interval_s=1.0))
    rng = np.random.default_rng(7)
    texture = rng.integers(0, 255, (HEIGHT, WIDTH * 2, 3), np.uint8)
    for k in range(round(seconds * FPS)):
        shift = (8 * k) % WIDTH
        image = np.ascontiguousarray(texture[:, shift : shift + WIDTH])
        when = t0 + timedelta(seconds=k / FPS)
        klv = encode_local_set(
            UasLocalSet(precision_time_us=to_unix_us(when), sensor_lat_deg=38.0, sensor_lon_deg=23.7)
        )
        writer.write(image, k / FPS, klv)
    writer.close()
    return out.getvalue()


def run(seconds: float) -> dict[str, object]:
    """Record ``seconds`` of video and measure the CPU it took."""
    t0 = datetime.now(UTC).replace(microsecond=0)
    reader = TsReader(io.BytesIO(make_stream(seconds, t0)))
    units = list(reader)
    reader.close()
    announced: list[RecordingSegment] = []
    offers: list[float] = []
    with tempfile.TemporaryDirectory(prefix="inus-bench-rec-") as tmp:
        cfg = RecordingConfig(queue_units=100_000)
        recorder = CameraRecorder(CameraFolder(Path(tmp), "uav1", "rgb"), cfg, announce=announced.append)
        recorder.start()
        cpu0 = time.process_time()
        for unit in units:
            if unit.pts is None:
                continue
            began = time.perf_counter()
            if isinstance(unit, KlvUnit):
                recorder.offer_klv(unit.data, unit.pts)
            else:
                data = bytes(unit.packet)
                stamp = t0 + timedelta(seconds=(unit.pts - START_PTS) / CLOCK_RATE)
                recorder.offer_video(data, unit.pts, unit.packet.dts, starts_stream(data), stamp)
            offers.append(time.perf_counter() - began)
        recorder.stop(timeout=120)
        cpu = time.process_time() - cpu0
    closed = [m for m in announced if m.change is SegmentChange.CLOSED]
    return {
        "quick": seconds < 60,
        "video_s": seconds,
        "width": WIDTH,
        "height": HEIGHT,
        "fps": FPS,
        "bitrate_kbps": BITRATE,
        "segments": len(closed),
        "recorded_mb": round(sum(m.bytes for m in closed) / 2**20, 2),
        "record_cpu_s": round(cpu, 3),
        "record_cpu_share_per_camera": round(cpu / seconds, 4),
        "goal_share": GOAL,
        "offer_us_p99": round(float(np.percentile(offers, 99)) * 1e6, 1),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10 s of video instead of 60 s")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    print(json.dumps(run(10.0 if args.quick else 60.0)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
