"""Detection benchmark: frames/s of the detection service against a bare onnxruntime loop, same model and frames.

- ``bare_fps``: ``session.run`` alone on pre-letterboxed input tensors, one frame per call;
- ``detector_fps``: the detector's ``detect`` (letterbox, inference, decoding, NMS) on decoded frames;
- ``service_fps``: frames published as JPEG over a local Mosquitto, detected by the service in this process,
  and detections received back; the publisher paces itself at 1.25 x the bare rate (a camera sends at its
  own rate; flooding would only measure dropping).

The thermal model gets synthetic grey 640x512 frames; a three-channel model (the RGB model) gets 1280x720 frames
rendered by the simulated world's survey UAV (``uav1/rgb``, seed 7, one every 3 s of flight).

``sliced_fps_3840x2160``: frames/s of sliced inference (``services.detection.slicing``, default settings: 1280x720
tiles with 128 px overlap and the downscaled full frame, one batch) with the shipped RGB model, whatever
``--model`` is, on the survey UAV's frames enlarged to 3840x2160. ``load_average`` is the machine's 1-minute load
at the end (the figures are worth what the machine's other work leaves them).

Run: .venv/bin/python -m bench.detection [--model models/thermal_detector.onnx] [--seconds 10] [--quick]
(prints one JSON object on its last line; ``--quick``: 1 s per side and 4 frames, for the test suite)
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import threading
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path

import cv2
import numpy as np

from bench.support.servers import local_mosquitto
from services.detection.config import CameraDetection, DetectionSettings
from services.detection.preprocess import letterbox, to_tensor
from services.detection.registry import MODELS_DIR
from services.detection.service import DetectionService, subscribe
from services.detection.slicing import SlicedDetector, SlicingConfig
from services.detection.yolo import YoloConfig, YoloDetector
from shared.bus import Bus, BusSettings, Delivery
from shared.contracts import topics
from shared.contracts.frames import FrameHeader, FrameRef

logger = logging.getLogger(__name__)

WIDTH, HEIGHT = 640, 512
KEYS = (
    "model",
    "input",
    "frame",
    "threads",
    "bare_fps",
    "detector_fps",
    "service_fps",
    "ratio",
    "detector_ratio",
    "frames_published",
    "detections_received",
    "sliced_fps_3840x2160",
    "sliced_tiles",
    "slicing",
    "load_average",
    "bare_side",
    "service_side",
    "quick",
)
"""The keys of the JSON object this bench prints."""
BARE_SIDE = "onnxruntime session.run on input tensors letterboxed beforehand, batch 1, same session options"
SERVICE_SIDE = (
    "JPEG frames published (QoS 0, paced at 1.25 x the bare rate) to a local Mosquitto; the detection service "
    "decodes, pre-processes, infers, decodes boxes, applies NMS and publishes Detections, counted on return; "
    "frames it could not take are dropped by design (frames_published - detections_received, warm-up included)"
)


def simulated_rgb_frames(count: int, seed: int = 7) -> list[np.ndarray]:
    """Colour 1280x720 frames (BGR) of the simulated world's survey UAV, one every 3 s of flight."""
    from services.sim.world.config import WorldConfig
    from services.sim.world.presets import resolve
    from services.sim.world.render import RenderOptions
    from services.sim.world.scene import get_world
    from services.sim.world.simcam import SimulatedCamera

    camera = SimulatedCamera(get_world(WorldConfig(seed=seed)), resolve("uav1/rgb"), seed, RenderOptions())
    return [camera.frame(i, 1.0 + 3.0 * i).result.image for i in range(count)]


def synthetic_frames(count: int, seed: int = 0) -> list[np.ndarray]:
    """Grey 640x512 thermal-like frames: a smooth background with warm blobs of person and car size."""
    rng = np.random.default_rng(seed)
    frames = []
    for _ in range(count):
        base = cv2.GaussianBlur(rng.integers(60, 140, (HEIGHT // 8, WIDTH // 8), dtype=np.uint8), (5, 5), 0)
        image = cv2.resize(base, (WIDTH, HEIGHT), interpolation=cv2.INTER_CUBIC)
        for _ in range(int(rng.integers(5, 15))):
            x, y = int(rng.integers(0, WIDTH - 50)), int(rng.integers(0, HEIGHT - 50))
            w, h = (int(rng.integers(6, 14)), int(rng.integers(10, 22))) if rng.random() < 0.6 else (40, 40)
            cv2.ellipse(image, (x + w // 2, y + h // 2), (w // 2, h // 2), 0, 0, 360, int(rng.integers(180, 250)), -1)
        frames.append(image)
    return frames


def bare_fps(detector: YoloDetector, frames: Sequence[np.ndarray], seconds: float) -> float:
    """Frames/s of ``session.run`` alone on the frames' input tensors (prepared beforehand), batch 1."""
    tensors = [
        to_tensor(
            letterbox(f, detector.input_size, detector.preprocess)[0], detector.model.channels, detector.preprocess
        )[None]
        for f in frames
    ]
    session, name = detector.model.session, detector.model.input_name
    session.run(None, {name: tensors[0]})
    done, started = 0, time.perf_counter()
    while time.perf_counter() - started < seconds:
        session.run(None, {name: tensors[done % len(tensors)]})
        done += 1
    return done / (time.perf_counter() - started)


def detector_fps(detector: YoloDetector, frames: Sequence[np.ndarray], seconds: float) -> float:
    """Frames/s of ``detector.detect`` (pre-processing, inference, decoding, NMS)."""
    detector.detect(frames[0])
    done, started = 0, time.perf_counter()
    while time.perf_counter() - started < seconds:
        detector.detect(frames[done % len(frames)])
        done += 1
    return done / (time.perf_counter() - started)


def sliced_fps(frames: Sequence[np.ndarray], seconds: float, threads: int | None) -> tuple[float, int, SlicingConfig]:
    """Frames/s of the shipped RGB model's sliced ``detect`` on the frames enlarged to 3840x2160 (at least two
    frames timed), the tiles per frame and the slicing settings used."""
    config = SlicingConfig()
    sliced = SlicedDetector(YoloDetector(YoloConfig(model=MODELS_DIR / "rgb_detector.onnx", threads=threads)), config)
    large = [cv2.resize(f, (3840, 2160), interpolation=cv2.INTER_LINEAR) for f in frames[:4]]
    sliced.detect(large[0])
    done, started = 0, time.perf_counter()
    while done < 2 or time.perf_counter() - started < seconds:
        sliced.detect(large[done % len(large)])
        done += 1
    return done / (time.perf_counter() - started), len(sliced.tiles(large[0])), config


def service_fps(
    model: Path, frames: Sequence[np.ndarray], seconds: float, rate: float, threads: int | None
) -> tuple[float, int, int]:
    """Detections messages/s coming back from the service while frames are published at ``rate`` frames/s,
    the frames published and the Detections received (warm-up included)."""
    jpegs = [cv2.imencode(".jpg", f, [cv2.IMWRITE_JPEG_QUALITY, 90])[1].tobytes() for f in frames]
    received: list[float] = []
    lock = threading.Lock()

    def on_detections(_delivery: Delivery) -> None:
        with lock:
            received.append(time.perf_counter())

    with local_mosquitto() as port:
        bus_settings = BusSettings(url=f"mqtt://127.0.0.1:{port}")
        settings = DetectionSettings(default=CameraDetection(detector=str(model)), threads=threads)
        stop = threading.Event()
        with (
            Bus(bus_settings, service="detection", instance="bench", persistent=False) as service_bus,
            Bus(bus_settings, service="benchcam", instance="0", persistent=False) as camera_bus,
        ):
            service = DetectionService(settings, service_bus.publish)
            subscribe(service, service_bus)
            camera_bus.subscribe(topics.Filters.DETECTIONS, on_detections)
            if not (service_bus.wait_connected() and camera_bus.wait_connected()):
                raise RuntimeError("benchmark buses did not connect")
            worker = threading.Thread(target=service.run, args=(stop,), daemon=True)
            worker.start()
            time.sleep(0.5)
            warmup = 1.0
            started = time.perf_counter()
            seq = 0
            height, width = frames[0].shape[:2]
            channels = 1 if frames[0].ndim == 2 else frames[0].shape[2]
            while time.perf_counter() - started < seconds + warmup:
                ref = FrameRef(
                    asset="bench",
                    camera="ir" if channels == 1 else "rgb",
                    seq=seq,
                    capture_time=datetime.now(UTC),
                    width=width,
                    height=height,
                    channels=channels,
                )
                camera_bus.publish_frame(FrameHeader(frame=ref), jpegs[seq % len(jpegs)])
                seq += 1
                pause = started + seq / rate - time.perf_counter()
                if pause > 0:
                    time.sleep(pause)
            time.sleep(0.5)
            stop.set()
            worker.join(5)
            logger.info("service counters: %s", service.stats())
    with lock:
        window = [t for t in received if started + warmup <= t <= started + warmup + seconds]
        total = len(received)
    return len(window) / seconds, seq, total


def main(argv: list[str] | None = None) -> None:
    """Measure bare, detector and service rates on the same model and frames; print one JSON object."""
    logging.basicConfig(level=logging.WARNING)
    parser = argparse.ArgumentParser(description="detection service vs bare onnxruntime frames/s")
    parser.add_argument("--model", type=Path, default=MODELS_DIR / "thermal_detector.onnx")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--frames", type=int, default=32)
    parser.add_argument("--threads", type=int, help="onnxruntime threads (default: all cores)")
    parser.add_argument("--quick", action="store_true", help="1 s per side, 4 frames (for the test suite)")
    args = parser.parse_args(argv)
    if args.quick:
        args.seconds, args.frames = 1.0, 4
    detector = YoloDetector(YoloConfig(model=args.model, threads=args.threads))
    frames = synthetic_frames(args.frames) if detector.model.channels == 1 else simulated_rgb_frames(args.frames)
    bare = bare_fps(detector, frames, args.seconds)
    pipeline = detector_fps(detector, frames, args.seconds)
    served, published, returned = service_fps(args.model, frames, args.seconds, 1.25 * bare, args.threads)
    rgb_frames = frames if detector.model.channels == 3 else simulated_rgb_frames(min(args.frames, 4))
    sliced, tiles, slicing = sliced_fps(rgb_frames, args.seconds, args.threads)
    result = {
        "model": args.model.name,
        "input": list(detector.input_size),
        "frame": list(frames[0].shape),
        "threads": args.threads,
        "bare_fps": round(bare, 2),
        "detector_fps": round(pipeline, 2),
        "service_fps": round(served, 2),
        "ratio": round(served / bare, 3),
        "detector_ratio": round(pipeline / bare, 3),
        "frames_published": published,
        "detections_received": returned,
        "sliced_fps_3840x2160": round(sliced, 3),
        "sliced_tiles": tiles + int(slicing.full_frame),
        "slicing": slicing.model_dump(mode="json"),
        "load_average": round(os.getloadavg()[0], 2),
        "bare_side": BARE_SIDE,
        "service_side": SERVICE_SIDE,
        "quick": args.quick,
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
