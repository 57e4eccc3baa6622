"""Soak: N cameras (pre-encoded thermal frames) and two USVs (pre-simulated scans) through the platform's services.

The services run as their own processes (``python -m services.<name>``: detection, localization, usv_fusion,
back end) on a private Mosquitto and nx-27017. A probe subscribed to every QoS 1 product (detections,
localized fixes, obstacle reports) measures the latency from capture time to its arrival; at the end the
store must hold every product the probe saw (``lost`` counts those it does not). Frames and scans are QoS 0
and dropped on purpose when a consumer falls behind (``frames_dropped_by_design`` is what the detector did
not analyse). ``rss_growth`` is the largest relative growth of a service's resident memory between the end of
the warm-up (``--warmup-s``, default the first 10 % of the run) and the end of the run; ``rss_growth_from_start``
is the same from the first second of the stream, and ``rss_timeline_mb`` samples every ``--sample-s``, so a
reader sees whether memory levels off. Stops by itself after ``--seconds`` and a bounded drain.

Run: .venv/bin/python bench/soak.py [--cameras 20] [--fps 5] [--scan-hz 10] [--seconds 600] [--warmup-s 60]
     .venv/bin/python bench/soak.py --quick   (2 cameras at 2 fps, scans at 2 Hz, 10 s: that it runs)
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from pymongo import MongoClient  # noqa: E402

from bench.support.servers import servers  # noqa: E402
from shared.bus import Bus, BusSettings, Delivery  # noqa: E402
from shared.contracts.examples import EXAMPLES, POSE  # noqa: E402
from shared.contracts.frames import FrameHeader, FrameRef, PoseQuality  # noqa: E402
from shared.contracts.topics import Filters, TopicKind  # noqa: E402
from shared.contracts.usv import LidarScanHeader  # noqa: E402

logger = logging.getLogger(__name__)

WIDTH, HEIGHT = 640, 512
WARMUP_FRACTION = 0.1
DRAIN_IDLE_S = 30.0
"""The drain ends when the store has gained nothing of what is missing for this long..."""
DRAIN_MAX_S = 180.0
"""...or after this long in all."""
START_S = 90.0
COLLECTIONS = {"detections": "detections", "localized": "localized", "obstacles": "obstacles"}
"""Probe channel -> the back end's collection."""
USVS = ("usv1", "usv2")
KEYS = (
    "cameras",
    "fps",
    "usvs",
    "scan_hz",
    "seconds",
    "frames_published",
    "scans_published",
    "products",
    "events_per_s",
    "frames_analysed_per_s",
    "latency_p50_ms",
    "latency_p99_ms",
    "lost",
    "lost_by_kind",
    "warmup_s",
    "rss_start_mb",
    "rss_end_mb",
    "rss_growth_by_service",
    "rss_growth",
    "rss_growth_from_start",
    "rss_timeline_mb",
    "load_average_1min",
    "services_alive",
    "quick",
)
"""The keys of the JSON object this bench prints."""


def thermal_frames(count: int, seed: int = 7) -> list[bytes]:
    """``count`` JPEG thermal frames: a cool, noisy background with a few warm people- and vehicle-sized blobs."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        image = rng.normal(60, 8, (HEIGHT, WIDTH)).clip(0, 255).astype(np.uint8)
        for _ in range(rng.integers(2, 6)):
            x, y = int(rng.integers(20, WIDTH - 60)), int(rng.integers(20, HEIGHT - 60))
            w, h = (int(rng.integers(6, 12)), int(rng.integers(16, 30))) if rng.random() < 0.6 else (40, 22)
            cv2.rectangle(image, (x, y), (x + w, y + h), int(rng.integers(180, 250)), -1)
        ok, data = cv2.imencode(".jpg", cv2.GaussianBlur(image, (3, 3), 0), [cv2.IMWRITE_JPEG_QUALITY, 85])
        assert ok
        out.append(bytes(data))
    return out


def scan_views() -> dict[str, np.ndarray]:
    """One simulated harbour pair's points per USV (simulated once, replayed)."""
    from evaluation.usv_fusion.simdata import simulate

    pair = simulate(990_777, "calm", 8)
    return {usv: view.points.astype(np.float32) for usv, view in zip(USVS, pair.views, strict=True)}


class Probe:
    """Records every QoS 1 product's id and capture-to-arrival latency."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.seen: dict[str, set[str]] = {k: set() for k in COLLECTIONS}
        self.latencies_ms: list[float] = []
        self.online: set[str] = set()

    def on_availability(self, delivery: Delivery) -> None:
        message: Any = delivery.message
        with self.lock:
            (self.online.add if message.state == "online" else self.online.discard)(message.service)

    def on(self, kind: str) -> Any:
        def handle(delivery: Delivery) -> None:
            message: Any = delivery.message
            capture = message.frame.capture_time if kind == "detections" else message.capture_time
            with self.lock:
                if kind != "obstacles" or message.obstacles:  # an empty report stores nothing
                    self.seen[kind].add(message.id)
                self.latencies_ms.append((delivery.received_at - capture.timestamp()) * 1000)

        return handle


def rss(pid: int) -> int:
    """Resident memory of ``pid`` (bytes)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    return 0


def start_service(name: str, env: dict[str, str], log_dir: Path) -> subprocess.Popen[bytes]:
    """``python -m services.<name>`` with its output in ``log_dir``."""
    log = (log_dir / f"{name}.log").open("wb")
    return subprocess.Popen([sys.executable, "-m", f"services.{name}"], cwd=ROOT, env=env, stdout=log, stderr=log)


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


class RssTimeline:
    """Each service's resident memory at the start of the stream, every ``period_s``, and at the end."""

    def __init__(self, services: dict[str, subprocess.Popen[bytes]], period_s: float, started: float) -> None:
        self.services = services
        self.period_s = period_s
        self.started = started
        self.times: list[float] = []
        self.values: dict[str, list[int]] = {n: [] for n in services}
        self.sample(started)

    def due(self, now: float) -> bool:
        """Whether the next periodic sample is due."""
        return now >= self.started + len(self.times) * self.period_s

    def sample(self, now: float) -> dict[str, int]:
        """Read every service's RSS now and keep it."""
        self.times.append(now - self.started)
        current = {n: rss(p.pid) for n, p in self.services.items()}
        for name, value in current.items():
            self.values[name].append(value)
        return current

    def as_json(self) -> dict[str, list[float]]:
        """``t_s`` and each service's samples, in MB."""
        return {"t_s": [round(t, 1) for t in self.times]} | {
            n: [round(v / 1e6, 1) for v in values] for n, values in self.values.items()
        }


def growth(start: dict[str, int], end: dict[str, int]) -> dict[str, float]:
    """Relative RSS growth per service."""
    return {n: round((end[n] - start[n]) / start[n], 3) for n in end if start.get(n)}


def run(cameras: int, fps: float, scan_hz: float, seconds: float, warmup_s: float, sample_s: float) -> dict[str, Any]:
    """The soak on its own broker (development config) and database; its logs stay in a temp folder."""
    workdir = Path(tempfile.mkdtemp(prefix="inus-soak-"))
    with servers(workdir, unlimited_queue=False) as (mqtt_url, mongo_uri, _server):
        return soak(workdir, mqtt_url, mongo_uri, cameras, fps, scan_hz, seconds, warmup_s, sample_s)


def soak(
    workdir: Path,
    mqtt_url: str,
    mongo_uri: str,
    cameras: int,
    fps: float,
    scan_hz: float,
    seconds: float,
    warmup_s: float,
    sample_s: float,
) -> dict[str, Any]:
    """Start the services, stream for ``seconds``, drain and measure."""
    database = f"soak_{uuid.uuid4().hex[:8]}"
    env = {
        **os.environ,
        "MQTT_URL": mqtt_url,
        "MONGO_URI": mongo_uri,
        "INUS_MQTT_SESSION_EXPIRY_S": "0",
        "INUS_BACKEND_DATABASE": database,
        "INUS_BACKEND_ADMIN_PASSWORD": "soak-admin-password-31",
        "INUS_BACKEND_PORT": "0",
        "INUS_DETECTION_THREADS": "1",
        "INUS_USV_FUSION_GROUPS": json.dumps({"harbour": list(USVS)}),
        "INUS_LOCALIZATION_GROUND": json.dumps({"kind": "ellipsoid", "height_m": 36.0}),
        "OMP_NUM_THREADS": "1",
    }
    services: dict[str, subprocess.Popen[bytes]] = {}
    settings = BusSettings(url=mqtt_url, session_expiry_s=0)
    probe = Probe()
    watcher = Bus(settings, service="soak_probe", instance="0", persistent=False)
    watcher.subscribe(Filters.DETECTIONS, probe.on("detections"))
    watcher.subscribe(Filters.LOCALIZED, probe.on("localized"))
    watcher.subscribe(Filters.OBSTACLES, probe.on("obstacles"))
    watcher.subscribe(Filters.SERVICE_AVAILABILITY, probe.on_availability)
    source = Bus(settings, service="ingest", instance="soak", persistent=False)
    frames = thermal_frames(8)
    views = scan_views()
    try:
        for name in ("backend", "detection", "localization", "usv_fusion"):
            services[name] = start_service(name, env, workdir)
        watcher.start()
        source.start()
        assert watcher.wait_connected(10) and source.wait_connected(10)
        wait_online(probe, services, workdir)
        load_start = os.getloadavg()[0]
        started = time.monotonic()
        timeline = RssTimeline(services, sample_s, started)
        first = {n: v[0] for n, v in timeline.values.items()}
        rss_start: dict[str, int] = {}
        counts = {"frames": 0, "scans": 0}
        next_frame, next_scan, seq = started, started, 0
        last_scan_t = datetime.now(UTC)
        frame_period, scan_period = 1.0 / (fps * cameras), 1.0 / (scan_hz * len(USVS))
        scan_header = EXAMPLES[TopicKind.LIDAR_SCANS]
        assert isinstance(scan_header, LidarScanHeader)
        while (now := time.monotonic()) < started + seconds:
            if not rss_start and now >= started + warmup_s:
                rss_start = timeline.sample(now)
            elif timeline.due(now):
                timeline.sample(now)
            if now >= next_frame:
                camera = seq % cameras
                ref = FrameRef(
                    asset=f"cam{camera:02d}",
                    camera="ir",
                    seq=seq // cameras,
                    capture_time=datetime.now(UTC),
                    width=WIDTH,
                    height=HEIGHT,
                    channels=1,
                    pose=POSE,
                    pose_quality=PoseQuality.INTERPOLATED,
                )
                source.publish_frame(FrameHeader(frame=ref), frames[seq % len(frames)])
                seq += 1
                counts["frames"] += 1
                next_frame += frame_period
            if now >= next_scan:
                usv = USVS[counts["scans"] % 2]
                points = views[usv]
                t = datetime.now(UTC) if usv == USVS[0] else last_scan_t
                last_scan_t = t
                header = scan_header.model_copy(
                    update={"asset": usv, "seq": counts["scans"] // 2, "capture_time": t, "n_points": len(points)}
                )
                source.publish_scan(header, points)
                counts["scans"] += 1
                next_scan += scan_period
            time.sleep(max(0.0, min(next_frame, next_scan) - time.monotonic()))
        elapsed = time.monotonic() - started
        rss_end = timeline.sample(time.monotonic())
        load_end = os.getloadavg()[0]
        lost_by_kind = drain(mongo_uri, database, probe)
        with probe.lock:
            products = sum(len(s) for s in probe.seen.values())
            latencies = list(probe.latencies_ms)
            by_kind = {k: len(v) for k, v in probe.seen.items()}
        after_warmup = growth(rss_start or first, rss_end)
        return {
            "cameras": cameras,
            "fps": fps,
            "usvs": len(USVS),
            "scan_hz": scan_hz,
            "seconds": round(elapsed, 1),
            "frames_published": counts["frames"],
            "scans_published": counts["scans"],
            "products": by_kind,
            "events_per_s": round(products / elapsed, 1),
            "frames_analysed_per_s": round(by_kind["detections"] / elapsed, 1),
            "latency_p50_ms": round(percentile(latencies, 50), 1),
            "latency_p99_ms": round(percentile(latencies, 99), 1),
            "lost": sum(lost_by_kind.values()),
            "lost_by_kind": lost_by_kind,
            "warmup_s": warmup_s,
            "rss_start_mb": {n: round(v / 1e6, 1) for n, v in (rss_start or first).items()},
            "rss_end_mb": {n: round(v / 1e6, 1) for n, v in rss_end.items()},
            "rss_growth_by_service": after_warmup,
            "rss_growth": max(after_warmup.values()) if after_warmup else None,
            "rss_growth_from_start": max(growth(first, rss_end).values(), default=None),
            "rss_timeline_mb": timeline.as_json(),
            "load_average_1min": {"start": round(load_start, 2), "end": round(load_end, 2), "cpus": os.cpu_count()},
            "services_alive": all(p.poll() is None for p in services.values()),
        }
    finally:
        source.stop()
        watcher.stop()
        for proc in services.values():
            proc.terminate()
        for proc in services.values():
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()


def wait_online(probe: Probe, services: dict[str, subprocess.Popen[bytes]], workdir: Path) -> None:
    """Block until every service said online (it subscribes before it says so)."""
    deadline = time.monotonic() + START_S
    while True:
        with probe.lock:
            missing = set(services) - probe.online
        if not missing:
            return
        dead = [n for n, p in services.items() if p.poll() is not None]
        if dead or time.monotonic() > deadline:
            raise RuntimeError(f"services not online: {sorted(missing)}, exited: {dead} (logs in {workdir})")
        time.sleep(0.1)


def drain(mongo_uri: str, database: str, probe: Probe) -> dict[str, int]:
    """Wait until the store holds every product the probe saw, while it still catches up (bounded); returns how
    many it lacks, per kind."""
    deadline = time.monotonic() + DRAIN_MAX_S
    best, progress_at = -1, time.monotonic()
    mongo: MongoClient[dict[str, Any]]
    with MongoClient(mongo_uri) as mongo:
        db: Any = mongo[database]
        while True:
            with probe.lock:
                seen = {k: set(v) for k, v in probe.seen.items()}
            missing = {}
            for kind, ids in seen.items():
                key = "report_id" if kind == "obstacles" else "_id"  # one document per obstacle of a report
                stored = {d[key] for d in db[COLLECTIONS[kind]].find({}, {key: 1})}
                missing[kind] = len(ids - stored)
            total = sum(missing.values())
            if best < 0 or total < best:
                best, progress_at = total, time.monotonic()
            if not total or time.monotonic() > min(deadline, progress_at + DRAIN_IDLE_S):
                return missing
            time.sleep(1.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cameras", type=int, default=20)
    parser.add_argument("--fps", type=float, default=5.0)
    parser.add_argument("--scan-hz", type=float, default=10.0)
    parser.add_argument("--seconds", type=float, default=600.0)
    parser.add_argument(
        "--warmup-s",
        type=float,
        default=None,
        help="RSS start is read this long into the stream (default: 10%% of --seconds); see docs/reliability.md",
    )
    parser.add_argument("--sample-s", type=float, default=30.0, help="RSS timeline period (s)")
    parser.add_argument("--quick", action="store_true", help="2 cameras at 2 fps, 2 Hz scans, 10 s (test suite)")
    args = parser.parse_args()
    if args.quick:
        args.cameras, args.fps, args.scan_hz, args.seconds, args.warmup_s, args.sample_s = 2, 2.0, 2.0, 10.0, 2.0, 2.0
    warmup_s = WARMUP_FRACTION * args.seconds if args.warmup_s is None else args.warmup_s
    if not 0 <= warmup_s < args.seconds or args.sample_s <= 0:
        parser.error("need 0 <= --warmup-s < --seconds and --sample-s > 0")
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    result = run(args.cameras, args.fps, args.scan_hz, args.seconds, warmup_s, args.sample_s)
    print(json.dumps({**result, "quick": args.quick}))


if __name__ == "__main__":
    main()
