"""Recording cost: CPU seconds per second of 720p H.264 video recorded (remuxed with its KLV; goal <= 0.02).

A 1280x720 H.264 stream at 30 fps and 2.5 Mbit/s with one ST 0601 KLV packet a frame (the demo UAV's
arrangement) is made first and demuxed into units, outside the measurement. Then the units are offered to a
camera recorder (``services.ingest.recorder``) as the capture thread does, as fast as it takes them, and the
recorder writes its 10 s segments into a temporary folder on this machine's disk. ``record_cpu_s`` is the
process's CPU time from the first offer until the recorder has closed its last segment (the offers and the
recorder's thread together); ``record_cpu_share_per_camera`` is that over the seconds of video recorded: the
share of one core a camera's recording takes. ``offer_us_p99``: the capture thread's cost of one offer.

Then replay (``seek_ms_*``, goal p95 < 500 ms): the recorded segments are served over HTTP as ingest serves
them and announced to a real back end (Mosquitto, nx-27017) with a tracked object's fixes for each seek, its first
sighting inside the recording; the workstation (webui/dist) in headless Chromium, logged in as an officer, has
each event row's Replay button clicked in turn. ``seek_ms`` is from the click to the replayed first-seen frame
presented (the first ``requestVideoFrameCallback`` frame at the time the video seeks to, its
``expectedDisplayTime``): the clip (30 s
from 3 s before) fetched, cut and remuxed by the back end from the segments, its boxes and objects fetched,
loaded into the video element and seeked. The quick mode replays 3 events, the full one 20.

Run: .venv/bin/python -m bench.recording            (60 s of video, 20 seeks)
     .venv/bin/python -m bench.recording --quick    (10 s of video, 3 seeks)
"""

from __future__ import annotations

import argparse
import functools
import io
import json
import logging
import sys
import tempfile
import threading
import time
from datetime import UTC, datetime, timedelta
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from bench.support.backend import OFFICER, WEBUI_DIST, served_backend  # noqa: E402
from bench.support.browser import headless_chromium  # noqa: E402
from bench.support.polling import wait_until  # noqa: E402
from bench.support.servers import servers  # noqa: E402
from services.ingest.assets import RecordingConfig  # noqa: E402
from services.ingest.recorder.files import CameraFolder  # noqa: E402
from services.ingest.recorder.recorder import CameraRecorder  # noqa: E402
from shared.contracts import topics  # noqa: E402
from shared.contracts.assets import AssetKind, AssetStatus, Availability, CameraInfo, StreamState  # noqa: E402
from shared.contracts.examples import EXAMPLES  # noqa: E402
from shared.contracts.localization import LocalizedObject  # noqa: E402
from shared.contracts.recordings import RecordingSegment, RecordingState, SegmentChange  # noqa: E402
from shared.contracts.topics import TopicKind  # noqa: E402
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
    "seeks",
    "seek_ms_p50",
    "seek_ms_p95",
    "seek_ms_max",
    "goal_seek_ms",
)
WIDTH, HEIGHT, FPS, BITRATE = 1280, 720, 30.0, 2500
GOAL = 0.02
GOAL_SEEK_MS = 500.0
ASSET, CAMERA = "uav1", "rgb"
LEAD_S = 3.0
"""The workstation replays an event from this long before its first sighting (webui/src/app/replay.js)."""
OBSERVER = """() => {
  const v = document.querySelector("video.video");
  const out = { frames: [] };
  window.inusSeeks = out;
  let armed = null;
  document.addEventListener("click", (ev) => {
    if (ev.target.closest(".ev-replay")) armed = { at: performance.now(), target: null };
  }, true);
  v.addEventListener("seeking", () => { if (armed) armed.target = v.currentTime; });
  const onFrame = (now, m) => {
    if (armed && armed.target !== null && m.mediaTime <= armed.target + 1e-3 && armed.target - m.mediaTime < 0.05) {
      out.frames.push(m.expectedDisplayTime - armed.at);
      armed = null;
    }
    v.requestVideoFrameCallback(onFrame);
  };
  v.requestVideoFrameCallback(onFrame);
}"""
"""Stamps, for each Replay click, the first frame presented at the time the video seeks to (ms after the click)."""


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


def run(seconds: float, seeks: int) -> dict[str, object]:
    """Record ``seconds`` of video and measure the CPU it took; then replay ``seeks`` events from it."""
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
        seek_ms = replay_seeks(Path(tmp), closed, t0, seconds, seeks)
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
        "seeks": len(seek_ms),
        "seek_ms_p50": round(float(np.percentile(seek_ms, 50)), 1),
        "seek_ms_p95": round(float(np.percentile(seek_ms, 95)), 1),
        "seek_ms_max": round(max(seek_ms), 1),
        "goal_seek_ms": GOAL_SEEK_MS,
    }


@functools.cache
def _quiet_handler(directory: str) -> type[SimpleHTTPRequestHandler]:
    class Handler(SimpleHTTPRequestHandler):
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, directory=directory, **kwargs)

        def log_message(self, format: str, *args: Any) -> None:
            return

    return Handler


def _fixes(k: int, first: datetime) -> list[LocalizedObject]:
    """Two fixes of a tracked object of the recorded camera, the first at ``first``: the back end makes its event."""
    example = EXAMPLES[TopicKind.LOCALIZED]
    assert isinstance(example, LocalizedObject)
    return [
        example.model_copy(
            update={
                "id": f"bench-seek-{k}-{n}",
                "timestamp": datetime.now(UTC),
                "object_id": f"bench-{k}",
                "asset": ASSET,
                "camera": CAMERA,
                "frame_seq": n,
                "capture_time": first + timedelta(seconds=0.2 * n),
            }
        )
        for n in range(2)
    ]


def replay_seeks(folder: Path, closed: list[RecordingSegment], t0: datetime, seconds: float, seeks: int) -> list[float]:
    """Serve the segments, announce them and ``seeks`` object events to a back end, click each one's Replay in
    the workstation: the click-to-first-replayed-frame times (ms)."""
    if not (WEBUI_DIST / "index.html").is_file():
        raise SystemExit("webui/dist is not built: run `make webui`")
    files = ThreadingHTTPServer(("127.0.0.1", 0), _quiet_handler(str(folder)))
    threading.Thread(target=files.serve_forever, daemon=True).start()
    base = f"http://127.0.0.1:{files.server_address[1]}"  # the ingest origin the back end is told to call
    span = seconds - LEAD_S - 2.0
    firsts = [t0 + timedelta(seconds=LEAD_S + 0.5 + span * (k + 0.5) / seeks) for k in range(seeks)]
    try:
        with (
            tempfile.TemporaryDirectory(prefix="inus-bench-replay-") as work,
            servers(Path(work)) as (mqtt_url, mongo_uri, _server),
            served_backend(mqtt_url, mongo_uri, ingest_origins=[base]) as backend,
        ):
            camera = CameraInfo(
                camera=CAMERA, width=WIDTH, height=HEIGHT, stream=StreamState.OK, recording=RecordingState.RECORDING
            )
            status = AssetStatus(
                id="bench-status",
                timestamp=datetime.now(UTC),
                asset=ASSET,
                kind=AssetKind.UAV,
                state=Availability.ONLINE,
                cameras=[camera],
            )
            backend.publish(topics.asset_status(ASSET), status)
            for m in closed:
                backend.publish(topics.recordings(ASSET, CAMERA), m.model_copy(update={"url": f"{base}/{m.path}"}))
            for k, first in enumerate(firsts):
                for fix in _fixes(k, first):
                    backend.publish(topics.localized(ASSET, CAMERA), fix)
            return _click_replays(backend.url, len(firsts))
    finally:
        files.shutdown()
        files.server_close()


def _replayed(page: Any, n: int) -> bool:
    """Whether the observer has stamped ``n`` replayed frames."""
    return bool(page.evaluate("window.inusSeeks.frames.length") >= n)


def _click_replays(url: str, count: int) -> list[float]:
    user, password = OFFICER
    with headless_chromium() as browser:
        page = browser.new_page(viewport={"width": 1600, "height": 900})
        page.goto(url + "/")
        page.fill("#login-user", user)
        page.fill("#login-pass", password)
        page.click("#login-submit")
        page.wait_for_selector("body.ready", timeout=60_000)
        page.check("#filter-ended")  # the bench's objects end (no new fixes) before their rows are clicked
        page.evaluate(OBSERVER)
        out: list[float] = []
        for k in range(count):
            button = f"#event-list li[data-id='bench-{k}'] .ev-replay"
            page.wait_for_selector(button, timeout=30_000)
            page.click(button)
            shown = functools.partial(_replayed, page, k + 1)
            if not wait_until(shown, timeout=30):
                raise RuntimeError(
                    f"replay {k}: no replayed frame within 30 s; page says {page.inner_text('.video-caption')}"
                )
            out.append(float(page.evaluate(f"window.inusSeeks.frames[{k}]")))
        return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10 s of video and 3 seeks instead of 60 s and 20")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    print(json.dumps(run(10.0, 3) if args.quick else run(60.0, 20)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
