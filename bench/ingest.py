"""Benchmark the ingest service: analysis throughput, CPU per extra WebRTC viewer, glass-to-glass latency.

Prints one JSON object on its last line:

- ``decode_publish_fps_1280x720``: frames one core decodes from a 1280x720 MPEG-4 file, aligns to telemetry
  (slerp), encodes as JPEG and publishes to a local Mosquitto, through the service's own source and publisher
  code, per CPU second of a process pinned to one CPU (the wall rate, lower when other jobs share that core,
  is reported beside it) (goal >= 30).
- ``extra_viewer_cpu_ratio``: the WHEP server (a child process: a 1280x720 30 fps camera, the shared H.264
  encoder, aiortc) is measured in CPU seconds in windows with 0, 1, 2, 3, 2, 1, 0 viewers; the mean cost of
  each viewer after the first over the first viewer's cost (goal < 0.15). The viewers are aiortc clients in
  this process that count the frames they receive without decoding them, so their own CPU does not compete.
- ``glass_to_glass_p50_ms``: the camera draws the wall-clock time into each frame as black/white squares at
  capture; headless Chromium plays the WHEP stream, and at each frame's expected display time reads the
  squares back from a canvas (goal p50 < 200 ms on loopback).

Run: ``.venv/bin/python bench/ingest.py [--quick]`` (about 70 s, ``--quick`` about 15 s with short windows; needs
mosquitto and /usr/bin/chromium).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import http.server
import json
import logging
import multiprocessing as mp
import os
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import aiohttp  # noqa: E402
import cv2  # noqa: E402
import numpy as np  # noqa: E402
from aiortc.codecs.base import Decoder  # noqa: E402
from aiortc.jitterbuffer import JitterFrame  # noqa: E402
from av.frame import Frame  # noqa: E402

from bench.support.browser import headless_chromium  # noqa: E402
from bench.support.servers import local_mosquitto  # noqa: E402
from services.ingest.alignment import PoseBuffer  # noqa: E402
from services.ingest.analysis import AnalysisPublisher, Captured  # noqa: E402
from services.ingest.assets import CameraConfig, FileSource, LiveConfig  # noqa: E402
from services.ingest.live import LiveEncoder  # noqa: E402
from services.ingest.pipeline import CameraPipeline  # noqa: E402
from services.ingest.sources import FileVideo, Grab  # noqa: E402
from services.ingest.whep import WhepServer  # noqa: E402
from shared.bus import Bus, BusSettings  # noqa: E402
from shared.contracts.common import AngleFrame, Attitude, CameraState, GeoPosition, GimbalAttitude  # noqa: E402
from shared.contracts.telemetry import Telemetry, TelemetrySource  # noqa: E402
from shared.geometry.camera import Intrinsics  # noqa: E402

logger = logging.getLogger("bench.ingest")

WIDTH, HEIGHT, FPS = 1280, 720, 30.0
BITRATE_KBPS = LiveConfig().bitrate_kbps
VIEWER_COUNTS = (0, 1, 2, 3, 2, 1, 0)
KEYS = (
    "decode_publish_fps_1280x720",
    "extra_viewer_cpu_ratio",
    "glass_to_glass_p50_ms",
    "decode_publish",
    "viewers",
    "glass_to_glass",
    "live",
    "cpus",
    "quick",
)
"""The keys of the JSON object this bench prints."""


@dataclass(frozen=True)
class Sizes:
    """How long each measurement runs."""

    decode_frames: int = 300
    viewer_window_s: float = 5.0
    settle_s: float = 1.5
    glass_s: float = 12.0


QUICK = Sizes(decode_frames=30, viewer_window_s=0.5, settle_s=0.5, glass_s=2.0)
BITS = 32
SQUARE = 24
ORIGIN_XY = (16, 16)


# --- a camera whose frames carry their capture time ----------------------------------------------


def scene(k: int) -> np.ndarray:
    """A 1280x720 frame with moving, textured content (so the encoders have real work)."""
    rng = np.random.default_rng(k % 8)
    image = cv2.resize(rng.integers(0, 255, (HEIGHT // 16, WIDTH // 16, 3), dtype=np.uint8), (WIDTH, HEIGHT))
    x = (k * 12) % (WIDTH - 200)
    cv2.rectangle(image, (x, 300), (x + 200, 420), (40, 200, 240), -1)
    cv2.putText(image, f"frame {k}", (60, 680), cv2.FONT_HERSHEY_SIMPLEX, 2.0, (255, 255, 255), 4)
    return image


def draw_stamp(image: np.ndarray, ms: int) -> None:
    """The time (ms mod 2^32) as two rows of squares: the bits, then their complement (a read check)."""
    x0, y0 = ORIGIN_XY
    cv2.rectangle(image, (x0 - 8, y0 - 8), (x0 + BITS * SQUARE + 8, y0 + 2 * SQUARE + 8), (128, 128, 128), -1)
    value = ms % (1 << BITS)
    for i in range(BITS):
        bit = (value >> (BITS - 1 - i)) & 1
        for row, on in ((0, bit), (1, 1 - bit)):
            colour = (255, 255, 255) if on else (0, 0, 0)
            top_left = (x0 + i * SQUARE, y0 + row * SQUARE)
            cv2.rectangle(image, top_left, (top_left[0] + SQUARE - 1, top_left[1] + SQUARE - 1), colour, -1)


class StampedCamera:
    """A VideoSource at a fixed rate whose frames show the wall-clock time of their capture."""

    description = "stamped test camera"

    def __init__(self, fps: float) -> None:
        self.period = 1.0 / fps
        self.frames = [scene(k) for k in range(30)]
        self._k = 0
        self._next = 0.0

    def open(self) -> None:
        self._next = time.monotonic()

    def read(self) -> Grab:
        delay = self._next - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        self._next += self.period
        image = self.frames[self._k % len(self.frames)].copy()
        self._k += 1
        now = time.time()
        draw_stamp(image, int(now * 1000))
        return Grab(image, datetime.fromtimestamp(now, UTC))

    def close(self) -> None:
        return None

    def wake(self) -> None:
        return None  # a read returns within one frame period


def serve_camera(port_out: Any, origin: str, bitrate_kbps: int) -> None:
    """Child process: one stamped camera -> CameraPipeline -> shared encoder -> WHEP, until terminated."""
    logging.basicConfig(level=logging.WARNING)
    live = {"fps": FPS, "bitrate_kbps": bitrate_kbps, "keyframe_interval_s": 2}
    cfg = CameraConfig.model_validate({"name": "cam", "source": {"kind": "sim"}, "live": live})
    encoder = LiveEncoder("bench/cam", cfg.live)
    pipeline = CameraPipeline(
        "bench", cfg, StampedCamera(FPS), intrinsics=lambda w, h: None, publisher=None, live=encoder
    )
    server = WhepServer({("bench", "cam"): encoder}, port=0, cors_origins=(origin,)).start()
    pipeline.start()
    threads = {t.name: t.native_id for t in threading.enumerate() if t.native_id is not None}
    port_out.put((server.port, threads["live-bench/cam"], threads["whep"]))
    threading.Event().wait()


# --- 1. decode, align, publish ---------------------------------------------------------------------


def telemetry(start: datetime, seconds: float) -> list[Telemetry]:
    """10 Hz samples of a turning UAV for the pose buffer."""
    out = []
    for k in range(int(seconds * 10) + 1):
        t = k / 10
        out.append(
            Telemetry(
                asset="bench",
                sample_time=start + timedelta(seconds=t),
                source=TelemetrySource.MAVLINK,
                position=GeoPosition(lat=38.1 + t * 1e-4, lon=23.78, alt_m=300.0),
                platform=Attitude(yaw_deg=(170 + 5 * t) % 360, pitch_deg=2.0, roll_deg=1.0),
                gimbal=GimbalAttitude(yaw_deg=(170 + 5 * t) % 360, pitch_deg=-45, roll_deg=0, frame=AngleFrame.EARTH),
                camera=CameraState(zoom=1.0, hfov_deg=60.0, vfov_deg=36.0),
            )
        )
    return out


def decode_publish(result: Any, video: str, broker_port: int, frames: int) -> None:
    """Child process pinned to one CPU: the service's file source and analysis publisher, every frame."""
    cpu = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpu})
    cv2.setNumThreads(1)
    start = datetime(2024, 5, 1, 10, 0, tzinfo=UTC)
    bus = Bus(BusSettings(url=f"mqtt://127.0.0.1:{broker_port}"), service="bench", persistent=False, presence=None)
    bus.start()
    bus.wait_connected(5)
    poses = PoseBuffer()
    poses.extend(telemetry(start, frames / FPS + 1))
    publisher = AnalysisPublisher(
        asset="bench",
        camera="cam",
        publish=bus.publish_frame,
        poses=poses,
        intrinsics=lambda w, h: Intrinsics.from_hfov(w, h, 60.0),
        jpeg_quality=85,
        max_pending=4,
        wait_s=1.0,
    )
    path = Path(video)
    source = FileVideo(FileSource(kind="file", path=path, realtime=False, loop=True, start_time=start), path)
    source.open()
    for _ in range(10):  # warm up
        grab = source.read()
        publisher.publish(Captured(grab.image, grab.capture_time, 1.0))
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(frames):
        grab = source.read()
        publisher.publish(Captured(grab.image, grab.capture_time, 1.0))
    wall, cpu_s = time.perf_counter() - t0, time.process_time() - c0
    source.close()
    bus.stop()
    result.put(
        {
            "fps_per_cpu_second": frames / cpu_s,
            "wall_fps": frames / wall,
            "cpu_ms_per_frame": 1000 * cpu_s / frames,
            "core_share_obtained": cpu_s / wall,
            "published": publisher.stats.published,
            "dropped": publisher.dropped,
            "load_average": os.getloadavg()[0],
        }
    )


def write_test_video(path: Path, frames: int = 120) -> None:
    """A 1280x720 MPEG-4 Part 2 file written by OpenCV."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), FPS, (WIDTH, HEIGHT))
    for k in range(frames):
        writer.write(scene(k))
    writer.release()


# --- 2. CPU per extra viewer -----------------------------------------------------------------------


def cpu_s(stat: Path) -> float:
    """User + system CPU seconds from a /proc stat file (a process: all its threads; or one thread)."""
    fields = stat.read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def cpu_split(pid: int, encoder_tid: int, loop_tid: int) -> tuple[float, float, float]:
    """CPU seconds of the whole server, of its encoder thread and of its WebRTC event-loop thread."""
    task = Path(f"/proc/{pid}/task")
    return (
        cpu_s(Path(f"/proc/{pid}/stat")),
        cpu_s(task / str(encoder_tid) / "stat"),
        cpu_s(task / str(loop_tid) / "stat"),
    )


class CountingDecoder(Decoder):
    """Stands in for the viewer's H.264 decoder: counts frames, decodes nothing (the viewer is a probe)."""

    frames = 0

    def decode(self, encoded_frame: JitterFrame) -> list[Frame]:
        CountingDecoder.frames += 1
        return []


async def open_viewer(http: aiohttp.ClientSession, url: str) -> tuple[Any, str]:
    """A recvonly aiortc peer connected to ``url``, and its WHEP session URL."""
    from aiortc import RTCConfiguration, RTCPeerConnection, RTCSessionDescription

    pc = RTCPeerConnection(RTCConfiguration(iceServers=[]))
    pc.addTransceiver("video", direction="recvonly")
    await pc.setLocalDescription(await pc.createOffer())
    response = await http.post(url, data=pc.localDescription.sdp, headers={"Content-Type": "application/sdp"})
    if response.status != 201:
        raise RuntimeError(f"WHEP answered {response.status}: {await response.text()}")
    await pc.setRemoteDescription(RTCSessionDescription(sdp=await response.text(), type="answer"))
    return pc, str(response.url.with_path(response.headers["Location"]))


async def viewer_costs(pid: int, tids: tuple[int, int], url: str, sizes: Sizes) -> dict[str, Any]:
    """Server CPU (cores) in windows with 0, 1, 2, 3, 2, 1, 0 viewers, in total and per thread.

    The up-and-down order cancels slow drifts of the shared machine's load; each count's windows are averaged.
    """
    import aiortc.rtcrtpreceiver as receiver

    receiver.get_decoder = lambda codec: CountingDecoder()
    sums: dict[int, list[tuple[float, float, float]]] = {n: [] for n in range(4)}
    received: dict[int, list[float]] = {n: [] for n in range(4)}
    viewers: list[tuple[Any, str]] = []
    async with aiohttp.ClientSession() as http:
        for n in VIEWER_COUNTS:
            while len(viewers) < n:
                viewers.append(await open_viewer(http, url))
            while len(viewers) > n:
                pc, location = viewers.pop()
                await http.delete(location)
                await pc.close()
            await asyncio.sleep(sizes.settle_s)
            before, frames0 = cpu_split(pid, *tids), CountingDecoder.frames
            await asyncio.sleep(sizes.viewer_window_s)
            after = cpu_split(pid, *tids)
            sums[n].append((after[0] - before[0], after[1] - before[1], after[2] - before[2]))
            received[n].append((CountingDecoder.frames - frames0) / sizes.viewer_window_s)
    window = sizes.viewer_window_s
    mean = {n: [statistics.mean(w[i] for w in sums[n]) / window for i in range(3)] for n in sums}
    total = [mean[n][0] for n in range(4)]
    first = total[1] - total[0]
    extra = (total[3] - total[1]) / 2
    return {
        "server_cpu_cores": [round(c, 4) for c in total],
        "encoder_thread_cpu_cores": [round(mean[n][1], 4) for n in range(4)],
        "webrtc_loop_thread_cpu_cores": [round(mean[n][2], 4) for n in range(4)],
        "frames_received_per_s_all_viewers": [round(statistics.mean(received[n])) for n in range(4)],
        "first_viewer_cpu_cores": round(first, 4),
        "extra_viewer_cpu_cores": round(extra, 4),
        "ratio": extra / first if first > 0 else float("nan"),
    }


# --- 3. glass to glass -----------------------------------------------------------------------------

PAGE = """<!doctype html><html><body style="margin:0;background:#000">
<video id="v" autoplay muted playsinline></video><canvas id="c" style="display:none"></canvas>
<script>
const BITS = %(bits)d, SQ = %(square)d, X0 = %(x0)d, Y0 = %(y0)d;
window.latencies = []; window.displayed = []; window.misreads = 0;
async function start(url) {
  const pc = new RTCPeerConnection({iceServers: []});
  pc.addTransceiver("video", {direction: "recvonly"});
  pc.ontrack = (e) => {
    try { e.receiver.jitterBufferTarget = 0; } catch (err) {}
    const v = document.getElementById("v");
    v.srcObject = e.streams[0] || new MediaStream([e.track]);
    v.requestVideoFrameCallback(onFrame);
  };
  await pc.setLocalDescription(await pc.createOffer());
  await new Promise((ok) => {
    if (pc.iceGatheringState === "complete") return ok();
    pc.onicegatheringstatechange = () => pc.iceGatheringState === "complete" && ok();
    setTimeout(ok, 2000);
  });
  const r = await fetch(url, {method: "POST", headers: {"Content-Type": "application/sdp"},
                              body: pc.localDescription.sdp});
  await pc.setRemoteDescription({type: "answer", sdp: await r.text()});
}
function onFrame(now, meta) {
  const v = document.getElementById("v"), c = document.getElementById("c");
  const shown = performance.timeOrigin + meta.expectedDisplayTime, seen = performance.timeOrigin + now;
  c.width = X0 + BITS * SQ + 8; c.height = Y0 + 2 * SQ + 8;
  const g = c.getContext("2d", {willReadFrequently: true});
  g.drawImage(v, 0, 0, c.width, c.height, 0, 0, c.width, c.height);
  const px = g.getImageData(0, 0, c.width, c.height).data;
  const lum = (x, y) => { const i = 4 * (y * c.width + x); return (px[i] + px[i + 1] + px[i + 2]) / 3; };
  let value = 0, ok = true;
  for (let i = 0; i < BITS; i++) {
    const x = X0 + i * SQ + SQ / 2, a = lum(x, Y0 + SQ / 2) > 128, b = lum(x, Y0 + SQ + SQ / 2) > 128;
    if (a === b) { ok = false; break; }
    value = value * 2 + (a ? 1 : 0);
  }
  if (ok) {
    const m = 2 ** BITS, lat = ((seen %% m) - value + m) %% m, shownLat = ((shown %% m) - value + m) %% m;
    if (lat < 10000) { window.latencies.push(lat); window.displayed.push(shownLat); } else window.misreads++;
  } else window.misreads++;
  v.requestVideoFrameCallback(onFrame);
}
</script></body></html>"""


@contextlib.contextmanager
def page_server() -> Iterator[str]:
    """Serve the player page on a free loopback port; yields its origin."""
    body = (PAGE % {"bits": BITS, "square": SQUARE, "x0": ORIGIN_XY[0], "y0": ORIGIN_XY[1]}).encode()

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args: object) -> None:
            return None

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()


def glass_to_glass(origin: str, url: str, seconds: float) -> dict[str, Any]:
    """Play the stream in headless Chromium and collect the latency of each displayed frame."""
    with headless_chromium() as browser:
        page = browser.new_page(viewport={"width": WIDTH, "height": HEIGHT})
        page.goto(origin + "/")
        t0 = time.monotonic()
        page.evaluate("url => start(url)", url)
        page.wait_for_function("window.latencies.length > 0", timeout=20_000)
        first_frame_s = time.monotonic() - t0
        page.evaluate("window.latencies = []; window.displayed = []; window.misreads = 0")
        time.sleep(seconds)
        latencies = page.evaluate("window.latencies")
        displayed = page.evaluate("window.displayed")
        misreads = page.evaluate("window.misreads")
    ordered = sorted(latencies)
    return {
        "samples": len(ordered),
        "misreads": misreads,
        "p50_ms": statistics.median(ordered),
        "p90_ms": ordered[int(0.9 * (len(ordered) - 1))],
        "expected_display_p50_ms": statistics.median(displayed),
        "first_frame_s": round(first_frame_s, 2),
    }


# --- main ------------------------------------------------------------------------------------------


def measure_live(ctx: Any, origin: str, bitrate_kbps: int, sizes: Sizes, *, glass: bool) -> dict[str, Any]:
    """Start a camera server at this bit rate; measure viewer costs (and glass to glass) against it."""
    ports: Any = ctx.Queue()
    server = ctx.Process(target=serve_camera, args=(ports, origin, bitrate_kbps), daemon=True)
    server.start()
    try:
        port, encoder_tid, loop_tid = ports.get(timeout=60)
        url = f"http://127.0.0.1:{port}/whep/bench/cam"
        out = asyncio.run(viewer_costs(server.pid or 0, (encoder_tid, loop_tid), url, sizes))
        if glass:
            out["glass"] = glass_to_glass(origin, url, sizes.glass_s)
    finally:
        server.terminate()
        server.join(10)
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the three measurements and print the JSON."""
    parser = argparse.ArgumentParser(prog="python bench/ingest.py", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="30 frames, 0.5 s viewer windows, 2 s in Chromium")
    args = parser.parse_args(argv)
    sizes = QUICK if args.quick else Sizes()
    logging.basicConfig(level=logging.WARNING)
    ctx = mp.get_context("spawn")
    with tempfile.TemporaryDirectory() as tmp:
        video = Path(tmp) / "bench.mp4"
        write_test_video(video)
        out: Any = ctx.Queue()
        with local_mosquitto() as broker_port:
            child = ctx.Process(target=decode_publish, args=(out, str(video), broker_port, sizes.decode_frames))
            child.start()
            decode = out.get(timeout=300)
            child.join(30)

    with page_server() as origin:
        viewers = measure_live(ctx, origin, BITRATE_KBPS, sizes, glass=True)
    glass = viewers.pop("glass")

    result = {
        "decode_publish_fps_1280x720": round(decode["fps_per_cpu_second"], 1),
        "extra_viewer_cpu_ratio": round(viewers["ratio"], 3),
        "glass_to_glass_p50_ms": round(glass["p50_ms"], 1),
        "decode_publish": {k: round(v, 3) if isinstance(v, float) else v for k, v in decode.items()},
        "viewers": {k: v for k, v in viewers.items() if k != "ratio"},
        "glass_to_glass": glass,
        "live": {
            "width": WIDTH,
            "height": HEIGHT,
            "fps": FPS,
            "codec": LiveConfig().codec,
            "bitrate_kbps": BITRATE_KBPS,
        },
        "cpus": os.cpu_count(),
        "quick": args.quick,
    }
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
