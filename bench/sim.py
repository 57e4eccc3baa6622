"""Simulator benchmark: camera frames rendered per second on one core (OpenCV limited to one thread).

``render_fps_1280x720`` renders the survey UAV's RGB camera (ground, shadows, objects, ground truth, sensor
noise) at successive frame times; ``frame_fps_1280x720`` adds the JPEG encoding a live asset does;
``thermal_fps_640x512`` is the thermal mast camera (with encoding). Rates are frames per CPU second of this
single-threaded process (median over ``FRAMES`` frames after a warm-up), which other work on a shared
machine does not change; ``*_wall`` give the same from wall-clock time. ``lidar_scans_per_s`` is the harbour
USV LiDAR (32 beams, 0.2° azimuth, one thread, wall clock) from ``services.sim.harbour.bench``.

Run: .venv/bin/python -m bench.sim [--quick]   (one JSON object on its last line; --quick: 5 frames, 0.5 s of LiDAR)
"""

from __future__ import annotations

import argparse
import json
import logging
import platform
import statistics
import time

import cv2

from services.sim.harbour.bench import lidar_scans_per_s
from services.sim.world.config import WorldConfig
from services.sim.world.presets import resolve
from services.sim.world.render import RenderOptions
from services.sim.world.scene import get_world
from services.sim.world.simcam import SimulatedCamera

logger = logging.getLogger(__name__)

FRAMES = 60
QUICK_FRAMES = 5
WARMUP = 3
KEYS = (
    "render_fps_1280x720",
    "frame_fps_1280x720",
    "thermal_fps_640x512",
    "render_fps_1280x720_wall",
    "frame_fps_1280x720_wall",
    "thermal_fps_640x512_wall",
    "lidar_scans_per_s",
    "frames",
    "opencv_threads",
    "machine",
    "quick",
)
"""The keys of the JSON object this bench prints."""


def _frame_times(camera: str, encode: bool, frames: int) -> tuple[list[float], list[float]]:
    """(CPU seconds, wall seconds) of each frame."""
    world = get_world(WorldConfig())
    _ = world.textures
    sim = SimulatedCamera(world, resolve(camera), seed=7, options=RenderOptions())
    fps = sim.cam.spec.fps
    cpu, wall = [], []
    for i in range(WARMUP + frames):
        c0, w0 = time.process_time(), time.perf_counter()
        frame = sim.frame(i, 20.0 + i / fps)
        if encode:
            cv2.imencode(".jpg", frame.result.image, [cv2.IMWRITE_JPEG_QUALITY, 85])
        if i >= WARMUP:
            cpu.append(time.process_time() - c0)
            wall.append(time.perf_counter() - w0)
    return cpu, wall


def _rate(seconds: list[float]) -> float:
    return round(1.0 / statistics.median(seconds), 2)


def camera_render_rates(frames: int = FRAMES) -> dict[str, float]:
    """Frames per second of the simulated cameras on one core (the camera-world part of the benchmark)."""
    cv2.setNumThreads(1)
    render, render_wall = _frame_times("uav1/rgb", encode=False, frames=frames)
    frame, frame_wall = _frame_times("uav1/rgb", encode=True, frames=frames)
    thermal, thermal_wall = _frame_times("mast1/thermal", encode=True, frames=frames)
    return {
        "render_fps_1280x720": _rate(render),
        "frame_fps_1280x720": _rate(frame),
        "thermal_fps_640x512": _rate(thermal),
        "render_fps_1280x720_wall": _rate(render_wall),
        "frame_fps_1280x720_wall": _rate(frame_wall),
        "thermal_fps_640x512_wall": _rate(thermal_wall),
    }


def main(argv: list[str] | None = None) -> None:
    """Print the benchmark's JSON object."""
    parser = argparse.ArgumentParser(prog="python -m bench.sim", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_FRAMES} frames per camera (for the test suite)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    frames = QUICK_FRAMES if args.quick else FRAMES
    result: dict[str, object] = dict(camera_render_rates(frames))
    lidar_s = 0.5 if args.quick else 3.0
    result["lidar_scans_per_s"] = round(lidar_scans_per_s(beams=32, azimuth_resolution_deg=0.2, seconds=lidar_s), 2)
    result["frames"] = frames
    result["opencv_threads"] = 1
    result["machine"] = platform.processor() or platform.machine()
    result["quick"] = args.quick
    print(json.dumps(result))


if __name__ == "__main__":
    main()
