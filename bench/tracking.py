"""Tracking benchmark: frames/s of each tracker through the service's per-frame path vs a bare OpenCV loop.

Both sides decode the same JPEG frames. The service side runs what the tracking service runs per frame
message: the bus's decoding of the MQTT payload (header JSON + JPEG bytes), ``TrackingService.handle_frame``
(JPEG decode, tracker update, lost checks, TrackUpdate message) and the JSON encoding of each update; only
the network send is left out. The bare side runs ``cv2.imdecode`` and ``tracker.update`` on the same bytes.
It also scores the multi-object tracker (MOTA, IDF1, HOTA, frames/s, the time of detection excluded) with
a simulated detector (true boxes jittered, missed, weakened, plus false alarms) on synthetic crossings seen
from a swaying UAV and on the simulated world's UAV and mast cameras. Prints one JSON object on its last line.

    .venv/bin/python bench/tracking.py [--frames 100] [--width 640 --height 360] [--trackers CSRT,KCF] [--rounds 2]
    .venv/bin/python bench/tracking.py --quick   (12 frames per tracker, one round, short MOT sequences)
"""

from __future__ import annotations

import argparse
import json
import logging
import platform
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from evaluation.tracking import synthetic
from evaluation.tracking.evaluate import eval_mot, eval_mot_sequence, track_detections
from evaluation.tracking.sequences import load_mot_sequence
from services.tracking.boxes import ScoredBox
from services.tracking.config import TrackingSettings
from services.tracking.egomotion import EgoMotionConfig
from services.tracking.mot import MotConfig
from services.tracking.service import TrackingService
from services.tracking.trackers import BUILTIN_KINDS, TrackerKind, parse_kind
from shared.bus.delivery import decode
from shared.contracts import topics
from shared.contracts.commands import TrackStartCommand
from shared.contracts.common import BBox, ObjectClass
from shared.contracts.frames import FrameHeader, FrameRef, encode_frame

logger = logging.getLogger("bench.tracking")

_cv2: Any = cv2  # its type stubs do not list the tracking API
_BARE = {
    TrackerKind.CSRT: _cv2.TrackerCSRT_create,
    TrackerKind.KCF: _cv2.TrackerKCF_create,
    TrackerKind.MIL: _cv2.TrackerMIL_create,
    TrackerKind.BOOSTING: _cv2.legacy.TrackerBoosting_create,
    TrackerKind.MEDIANFLOW: _cv2.legacy.TrackerMedianFlow_create,
    TrackerKind.MOSSE: _cv2.legacy.TrackerMOSSE_create,
    TrackerKind.TLD: _cv2.legacy.TrackerTLD_create,
}
KEYS = (
    "trackers",
    "frames_per_round",
    "method",
    "frame_size",
    "jpeg_decode",
    "mot_simulated_detector",
    "machine",
    "quick",
)
"""The keys of the JSON object this bench prints."""
_LEGACY = {TrackerKind.BOOSTING, TrackerKind.MEDIANFLOW, TrackerKind.MOSSE, TrackerKind.TLD}


def _sequence(
    n_frames: int, width: int, height: int
) -> tuple[list[bytes], list[bytes], tuple[float, float, float, float]]:
    target = synthetic.MovingObject("vehicle", (60, 48), (100, 100), (2.5, 1.0), hue=110)
    seq = synthetic.render([target], width=width, height=height, n_frames=n_frames, seed=7)
    jpegs = [cv2.imencode(".jpg", f, [cv2.IMWRITE_JPEG_QUALITY, 90])[1].tobytes() for f in seq.frames]
    payloads = []
    for t, jpeg in enumerate(jpegs):
        ref = FrameRef(asset="uav1", camera="rgb", seq=t, capture_time=datetime.now(UTC), width=width, height=height)
        payloads.append(encode_frame(FrameHeader(frame=ref), jpeg))
    first = seq.boxes[1][0]
    assert first is not None
    return jpegs, payloads, first


def _start(kind: TrackerKind, payloads: list[bytes], box: tuple[float, float, float, float]) -> TrackingService:
    service = TrackingService(TrackingSettings())
    first = decode(topics.frames("uav1", "rgb"), payloads[0], False, 0.0)
    assert isinstance(first.message, FrameHeader) and isinstance(first.data, bytes)
    service.handle_frame(first.message, first.data)
    x, y, w, h = box
    command = TrackStartCommand(
        asset="uav1",
        camera="rgb",
        issued_by="bench",
        box=BBox(x1=x, y1=y, x2=x + w, y2=y + h),
        tracker=kind,
        label=ObjectClass.VEHICLE,
        frame_seq=0,
    )
    service.handle_start(command)
    return service


def _lockstep(
    kind: TrackerKind, jpegs: list[bytes], payloads: list[bytes], box: tuple[float, float, float, float]
) -> tuple[float, float, int]:
    """Run both sides frame by frame, alternating which goes first; sum their times over the frames where
    the service was still tracking (a lost track stops updating, which would flatter the service)."""
    bare = _BARE[kind]()
    first = cv2.imdecode(np.frombuffer(jpegs[0], np.uint8), cv2.IMREAD_COLOR)
    bare.init(first, tuple(box) if kind in _LEGACY else tuple(round(v) for v in box))
    service = _start(kind, payloads, box)
    topic = topics.frames("uav1", "rgb")
    bare_s = service_s = 0.0
    counted = 0

    def bare_step(jpeg: bytes) -> float:
        began = time.perf_counter()
        bare.update(cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR))
        return time.perf_counter() - began

    def service_step(payload: bytes) -> tuple[float, bool]:
        began = time.perf_counter()
        delivery = decode(topic, payload, False, 0.0)
        header, image = delivery.message, delivery.data
        assert isinstance(header, FrameHeader) and isinstance(image, bytes)
        tracking = False
        for _topic, message in service.handle_frame(header, image):
            message.to_json()
            tracking = getattr(message, "state", None) == "tracking"
        return time.perf_counter() - began, tracking

    for t in range(1, len(jpegs)):
        if t % 2:
            spent_bare = bare_step(jpegs[t])
            spent_service, tracking = service_step(payloads[t])
        else:
            spent_service, tracking = service_step(payloads[t])
            spent_bare = bare_step(jpegs[t])
        if tracking:
            bare_s, service_s, counted = bare_s + spent_bare, service_s + spent_service, counted + 1
    return bare_s, service_s, counted


def _score(scores: list[dict[str, float]], frames: int, seconds: float) -> dict[str, Any]:
    return {
        "frames": frames,
        "mota": round(float(np.mean([s["mota"] for s in scores])), 4),
        "idf1": round(float(np.mean([s["idf1"] for s in scores])), 4),
        "hota": round(float(np.mean([s["hota"] for s in scores])), 4),
        "id_switches": int(sum(s["id_switches"] for s in scores)),
        "fps": round(frames / seconds, 1),
    }


def _mot_synthetic(sequences: int = 3, n_frames: int = 80) -> dict[str, Any]:
    """Crossing targets seen from a swaying UAV (320 x 240), simulated detections."""
    scores, seconds = [], 0.0
    for seed in range(sequences):
        seq = synthetic.crossing(n_frames=n_frames, camera=synthetic.shaking_camera(amplitude=20.0), seed=seed)
        rng = np.random.default_rng(seed)
        detections = [synthetic.simulated_detections(seq.truth(t), (320, 240), rng) for t in range(n_frames)]
        began = time.perf_counter()
        predictions = track_detections(detections, seq.frames)
        seconds += time.perf_counter() - began
        scores.append(eval_mot(seq.mot_rows(), predictions))
    return _score(scores, sequences * n_frames, seconds)


def _mot_sim_world(n_frames: int) -> dict[str, Any]:
    """The simulated world's UAV and mast cameras (services/sim/world), simulated detections from its truth."""
    from services.sim.world.export import export_dataset

    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        summary = export_dataset(
            tmp,
            n_frames=n_frames,
            cameras=("uav1/rgb", "mast1/thermal"),
            variants=("day",),
            start_s=60.0,
            progress=False,
        )
        for seq in summary.sequences:
            folder = Path(tmp) / seq.name
            truth = load_mot_sequence(folder).truth
            rng = np.random.default_rng(0)

            def detect(t: int, image: np.ndarray, truth: np.ndarray = truth, rng: Any = rng) -> list[ScoredBox]:
                rows = truth[truth[:, 0] == t + 1]
                boxes = [((r[2], r[3], r[4], r[5]), "object") for r in rows]
                return synthetic.simulated_detections(boxes, (image.shape[1], image.shape[0]), rng)

            fixed = seq.camera.startswith("mast")
            config = MotConfig(ego_motion=EgoMotionConfig(enabled=not fixed))
            began = time.perf_counter()
            scores = eval_mot_sequence(folder, detect, config, progress=False)
            out[seq.camera] = {**_score([scores], seq.frames, time.perf_counter() - began), "ego_motion": not fixed}
    return out


def main() -> None:
    """Run the benchmark and print its JSON."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=100, help="frames per run (default 100)")
    parser.add_argument("--width", type=int, default=640, help="frame width (default 640)")
    parser.add_argument("--height", type=int, default=360, help="frame height (default 360)")
    parser.add_argument("--rounds", type=int, default=2, help="runs per tracker, their times added")
    parser.add_argument("--sim-frames", type=int, default=100, help="frames per simulated-world sequence")
    parser.add_argument("--no-sim", action="store_true", help="skip the simulated-world MOT sequences")
    parser.add_argument("--trackers", default=",".join(k.value for k in BUILTIN_KINDS), help="comma-separated")
    parser.add_argument("--quick", action="store_true", help="12 frames, one round, 10-frame MOT sequences")
    args = parser.parse_args()
    if args.quick:
        args.frames, args.rounds, args.sim_frames = 12, 1, 10
    logging.basicConfig(level=logging.WARNING)
    kinds = [parse_kind(name) for name in args.trackers.split(",") if name.strip()]
    jpegs, payloads, box = _sequence(args.frames, args.width, args.height)
    results: dict[str, dict[str, float | int]] = {}
    for kind in kinds:
        bare_s = service_s = 0.0
        counted = 0
        for _ in range(args.rounds):
            b, sv, n = _lockstep(kind, jpegs, payloads, box)
            bare_s, service_s, counted = bare_s + b, service_s + sv, counted + n
        if counted == 0:
            results[kind.value] = {"service_fps": 0.0, "bare_fps": 0.0, "ratio": 0.0, "frames_compared": 0}
            continue
        served, bare = counted / service_s, counted / bare_s
        results[kind.value] = {
            "service_fps": round(served, 1),
            "bare_fps": round(bare, 1),
            "ratio": round(served / bare, 3),
            "frames_compared": counted,
        }
        print(f"{kind.value:>10}: service {served:8.1f} fps, bare {bare:8.1f} fps, ratio {served / bare:.3f}")
    report = {
        "trackers": results,
        "frames_per_round": args.frames - 1,
        "method": "lock-step: each frame timed on both sides in turn, over frames the service tracked",
        "frame_size": [args.width, args.height],
        "jpeg_decode": "included on both sides",
        "mot_simulated_detector": {
            "synthetic_crossings": _mot_synthetic(1, 20) if args.quick else _mot_synthetic(),
            **({} if args.no_sim else _mot_sim_world(args.sim_frames)),
        },
        "machine": f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}, "
        f"OpenCV {cv2.__version__}, {cv2.getNumThreads()} OpenCV threads",
        "quick": args.quick,
    }
    print(json.dumps(report))


if __name__ == "__main__":
    main()
