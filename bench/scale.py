"""Scale-out benchmark: 1, then 2 detection workers on one MQTT v5 shared subscription, same stream of frames.

Each worker is a separate ``python -m services.detection`` process limited to one inference thread
(``INUS_DETECTION_THREADS=1``, ``OMP_NUM_THREADS=1``, ``OPENCV_FOR_THREADS_NUM=1``) and, with ``--pin``, to one
CPU core. Pre-encoded 640x512 thermal-like JPEG frames are published to a local Mosquitto at one rate for
both runs, ``--overload`` x twice the bare one-thread model rate, faster than even two workers absorb; the
workers drop what they cannot take (``saturated`` says every worker dropped some). Throughput is the rate of
Detections messages received back during the measurement window; ``duplicates`` counts frames (by
sequence number) that came back more than once. With ``--repeats N`` the runs alternate (1, 2, 1, 2...)
and the medians are reported. ``worker_cores_used`` and ``worker_cpu_ms_per_frame`` (one, two workers) tell
a machine busy with other work (fewer cores used) from workers that slow each other (more CPU per frame).
Default model: models/thermal_detector.onnx; without it a small convolutional YOLOv8-layout model is built
with the ``onnx`` helper API (``model`` says which).

Run: .venv/bin/python -m bench.scale [--seconds 12] [--warmup 3] [--quick] (prints one JSON object on its last line;
``--quick``: 2 s windows after 1 s of warm-up, for the test suite)
"""

from __future__ import annotations

import argparse
import ast
import json
import logging
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import cv2
import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # `python bench/scale.py` (make bench) as well as `python -m bench.scale`
    sys.path.insert(0, str(ROOT))

from bench.detection import HEIGHT, WIDTH, bare_fps, synthetic_frames  # noqa: E402
from bench.support.servers import local_mosquitto  # noqa: E402
from services.detection.registry import MODELS_DIR  # noqa: E402
from services.detection.yolo import YoloConfig, YoloDetector  # noqa: E402
from services.stack.health import AvailabilityWatcher  # noqa: E402
from shared.bus import Bus, BusSettings, Delivery  # noqa: E402
from shared.contracts import topics  # noqa: E402
from shared.contracts.assets import Availability  # noqa: E402
from shared.contracts.detections import Detections  # noqa: E402
from shared.contracts.frames import FrameHeader, FrameRef  # noqa: E402

logger = logging.getLogger(__name__)

ASSET = "bench"
STOPPING = re.compile(r"stopping: (\{.*\})")
KEYS = (
    "model",
    "cpus",
    "load_avg_1m",
    "bare_fps_1_thread",
    "published_fps",
    "one_worker_fps",
    "two_worker_fps",
    "ratio",
    "duplicates",
    "worker_cores_used",
    "worker_cpu_ms_per_frame",
    "saturated",
    "runs_fps",
    "processed_per_worker",
    "seconds",
    "repeats",
    "quick",
)
"""The keys of the JSON object this bench prints."""


def fallback_model(path: Path) -> Path:
    """A small convolutional YOLOv8-layout model (``[B, 1, H, W]`` -> ``[B, 6, N]``), random weights, seed 0."""
    rng = np.random.default_rng(0)
    channels = [1, 16, 32, 64, 64]
    nodes, inits = [], []
    source = "images"
    for i in range(len(channels) - 1):
        weight = rng.normal(0, 0.1, (channels[i + 1], channels[i], 3, 3)).astype(np.float32)
        inits += [
            numpy_helper.from_array(weight, f"w{i}"),
            numpy_helper.from_array(np.zeros(channels[i + 1], np.float32), f"b{i}"),
        ]
        nodes += [
            helper.make_node("Conv", [source, f"w{i}", f"b{i}"], [f"c{i}"], pads=[1, 1, 1, 1], strides=[2, 2]),
            helper.make_node("Relu", [f"c{i}"], [f"r{i}"]),
        ]
        source = f"r{i}"
    head = rng.normal(0, 0.1, (6, channels[-1], 1, 1)).astype(np.float32)
    inits += [
        numpy_helper.from_array(head, "wh"),
        numpy_helper.from_array(np.full(6, -8.0, np.float32), "bh"),
        numpy_helper.from_array(np.array([0, 6, -1], np.int64), "shape"),
    ]
    nodes += [
        helper.make_node("Conv", [source, "wh", "bh"], ["h"]),
        helper.make_node("Sigmoid", ["h"], ["s"]),
        helper.make_node("Reshape", ["s", "shape"], ["output0"]),
    ]
    graph = helper.make_graph(
        nodes,
        "bench_detector",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, ["batch", 1, HEIGHT, WIDTH])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, ["batch", 6, "anchors"])],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    for key, value in {"names": "{0: 'person', 1: 'car'}", "imgsz": f"[{HEIGHT}, {WIDTH}]"}.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return path


@dataclass
class Run:
    """What came back during one run."""

    workers: int
    rate: float
    published: int = 0
    window: list[int] = field(default_factory=list)
    seqs: Counter[int] = field(default_factory=Counter)
    stats: list[dict[str, int]] = field(default_factory=list)
    cpu_s: float = 0.0
    """CPU seconds all workers used during the measurement window."""


def cpu_seconds(pids: Sequence[int]) -> float:
    """User + system CPU time of the processes so far (every thread), from /proc/<pid>/stat."""
    ticks = os.sysconf("SC_CLK_TCK")
    total = 0
    for pid in pids:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        total += int(fields[11]) + int(fields[12])
    return total / ticks


def worker_env(url: str, model: Path, instance: str, group: str) -> dict[str, str]:
    """The environment of one single-threaded detection worker."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("INUS_")}
    env.update(
        MQTT_URL=url,
        PYTHONPATH=str(ROOT),
        INUS_DETECTION_INSTANCE=instance,
        INUS_DETECTION_SHARE_GROUP=group,
        INUS_DETECTION_DEFAULT__DETECTOR=str(model),
        INUS_DETECTION_THREADS="1",
        OMP_NUM_THREADS="1",
        OPENCV_FOR_THREADS_NUM="1",
        INUS_MQTT_SESSION_EXPIRY_S="0",
    )
    return env


def start_worker(env: dict[str, str], log: Path, cpu: int | None) -> subprocess.Popen[bytes]:
    """``python -m services.detection`` in its own process, pinned to ``cpu`` when given (before it loads)."""
    with log.open("wb") as handle:
        proc = subprocess.Popen(
            [sys.executable, "-m", "services.detection"], env=env, stdout=handle, stderr=subprocess.STDOUT
        )
    if cpu is not None:
        os.sched_setaffinity(proc.pid, {cpu})
    return proc


def wait_online(port: int, instances: Sequence[str], timeout: float = 60.0) -> None:
    watcher = AvailabilityWatcher("127.0.0.1", port)
    watcher.start()
    try:
        deadline = time.monotonic() + timeout
        while not all(watcher.state("detection", i) is Availability.ONLINE for i in instances):
            if time.monotonic() > deadline:
                raise TimeoutError(f"detection workers {list(instances)} not online after {timeout}s")
            time.sleep(0.1)
    finally:
        watcher.stop()


def measure(port: int, model: Path, jpegs: Sequence[bytes], workers: int, rate: float, args: argparse.Namespace) -> Run:
    """Start ``workers`` processes, publish at ``rate`` for warm-up + window, collect the Detections."""
    url = f"mqtt://127.0.0.1:{port}"
    group = f"bench{workers}"
    camera = f"scale{workers}"
    instances = [f"w{workers}x{i}" for i in range(workers)]
    cores = sorted(os.sched_getaffinity(0))
    run = Run(workers=workers, rate=rate)
    lock = threading.Lock()
    started = [0.0]

    def on_detections(delivery: Delivery) -> None:
        message = delivery.message
        if not isinstance(message, Detections) or message.frame.camera != camera:
            return
        now = time.perf_counter()
        with lock:
            run.seqs[message.frame.seq] += 1
            if started[0] + args.warmup <= now <= started[0] + args.warmup + args.seconds:
                run.window.append(message.frame.seq)

    settings = BusSettings(url=url)
    with tempfile.TemporaryDirectory() as tmp:
        procs = [
            start_worker(
                worker_env(url, model, name, group),
                Path(tmp) / f"{name}.log",
                cores[i % len(cores)] if args.pin and len(cores) > 1 else None,
            )
            for i, name in enumerate(instances)
        ]
        try:
            wait_online(port, instances)
            with (
                Bus(settings, service="benchcam", instance=camera, persistent=False) as publisher,
                Bus(settings, service="benchsink", instance=camera, persistent=False) as sink,
            ):
                sink.subscribe(topics.Filters.camera(ASSET, camera, "detections"), on_detections)
                if not (publisher.wait_connected() and sink.wait_connected()):
                    raise RuntimeError("benchmark buses did not connect")
                time.sleep(0.5)
                started[0] = time.perf_counter()
                pids = [p.pid for p in procs]
                cpu_open: float | None = None
                while time.perf_counter() - started[0] < args.warmup + args.seconds:
                    if cpu_open is None and time.perf_counter() - started[0] >= args.warmup:
                        cpu_open = cpu_seconds(pids)
                    seq = run.published
                    ref = FrameRef(
                        asset=ASSET,
                        camera=camera,
                        seq=seq,
                        capture_time=datetime.now(UTC),
                        width=WIDTH,
                        height=HEIGHT,
                        channels=1,
                    )
                    publisher.publish_frame(FrameHeader(frame=ref), jpegs[seq % len(jpegs)])
                    run.published += 1
                    pause = started[0] + run.published / rate - time.perf_counter()
                    if pause > 0:
                        time.sleep(pause)
                run.cpu_s = cpu_seconds(pids) - (cpu_open or 0.0)
                time.sleep(1.0)
        finally:
            for proc in procs:
                proc.send_signal(signal.SIGTERM)
            for proc in procs:
                try:
                    proc.wait(10)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(5)
        for name in instances:
            text = (Path(tmp) / f"{name}.log").read_text(errors="replace")
            if os.environ.get("BENCH_SCALE_LOGS"):
                print(f"--- {name}\n{text[-3000:]}", file=sys.stderr)
            found = STOPPING.findall(text)
            run.stats.append(ast.literal_eval(found[-1]) if found else {})
    return run


def main(argv: list[str] | None = None) -> None:
    """Measure one and two workers; print one JSON object."""
    logging.basicConfig(level=logging.WARNING)
    parser = argparse.ArgumentParser(description="detection scale-out on a shared subscription")
    parser.add_argument("--model", type=Path, default=MODELS_DIR / "thermal_detector.onnx")
    parser.add_argument("--seconds", type=float, default=12.0, help="measurement window per run")
    parser.add_argument("--warmup", type=float, default=3.0, help="publishing before the window opens")
    parser.add_argument("--overload", type=float, default=1.5, help="publish rate over two workers' bare rate")
    parser.add_argument("--repeats", type=int, default=1, help="alternating 1- and 2-worker runs (medians)")
    parser.add_argument("--frames", type=int, default=32, help="distinct pre-encoded frames")
    parser.add_argument("--pin", action=argparse.BooleanOptionalAction, default=True, help="one core per worker")
    parser.add_argument("--quick", action="store_true", help="2 s windows, 1 s warm-up, 8 frames")
    args = parser.parse_args(argv)
    if args.quick:
        args.seconds, args.warmup, args.frames, args.repeats = 2.0, 1.0, 8, 1
    with tempfile.TemporaryDirectory() as tmp:
        model, built = args.model, False
        if not model.is_file():
            model, built = fallback_model(Path(tmp) / "bench_detector.onnx"), True
        images = synthetic_frames(args.frames)
        jpegs = [cv2.imencode(".jpg", f, [cv2.IMWRITE_JPEG_QUALITY, 90])[1].tobytes() for f in images]
        bare = bare_fps(YoloDetector(YoloConfig(model=model, threads=1)), images, 1.0 if args.quick else 3.0)
        rate = args.overload * 2 * bare
        runs: dict[int, list[Run]] = {1: [], 2: []}
        with local_mosquitto() as port:
            for _ in range(args.repeats):
                for workers in (1, 2):
                    runs[workers].append(measure(port, model, jpegs, workers, rate, args))
    fps = {w: [len(r.window) / args.seconds for r in rs] for w, rs in runs.items()}
    one_fps, two_fps = statistics.median(fps[1]), statistics.median(fps[2])
    every = runs[1] + runs[2]
    result = {
        "model": "built: 4-conv YOLOv8-layout (onnx helper API)" if built else model.name,
        "cpus": os.cpu_count(),
        "load_avg_1m": round(os.getloadavg()[0], 2),
        "bare_fps_1_thread": round(bare, 2),
        "published_fps": round(rate, 1),
        "one_worker_fps": round(one_fps, 2),
        "two_worker_fps": round(two_fps, 2),
        "ratio": round(two_fps / one_fps, 3) if one_fps else None,
        "duplicates": sum(1 for r in every for n in r.seqs.values() if n > 1),
        "worker_cores_used": [round(statistics.median(r.cpu_s for r in runs[w]) / args.seconds, 2) for w in (1, 2)],
        "worker_cpu_ms_per_frame": [
            round(1000 * statistics.median(r.cpu_s / max(1, len(r.window)) for r in runs[w]), 2) for w in (1, 2)
        ],
        "saturated": all(s.get("dropped", 0) + s.get("stale", 0) > 0 for r in every for s in r.stats),
        "runs_fps": {str(w): [round(v, 2) for v in values] for w, values in fps.items()},
        "processed_per_worker": [[s.get("processed") for s in r.stats] for r in every],
        "seconds": args.seconds,
        "repeats": args.repeats,
        "quick": args.quick,
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
