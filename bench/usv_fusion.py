"""USV fusion benchmark: scan pairs per second end to end through the service's code path.

Each pair is replayed as the service receives it: both scans encoded as bus messages (header JSON +
float32 points), decoded by the bus's own ``decode``, handed to ``FusionService.handle_scan`` (checks,
pairing by capture time, the whole MGNN-DANet pipeline, the ObstacleReport) and the report JSON-encoded;
only the network send is left out. Scenes: held-out simulated harbour pairs with 12 to 20 obstacles (the
goal's "up to 20"), sea states in turn, HDL-32E. One process, one onnxruntime thread. ``pairs_per_s`` is
wall-clock throughput; ``pairs_per_cpu_s`` divides by the process's CPU time instead, which stays
meaningful when other jobs share the cores (the load average is printed too). Prints one JSON object on
its last line.

    .venv/bin/python bench/usv_fusion.py [--scenes 12] [--rounds 3] [--obstacles 12:20] [--quick]
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import platform
import time
from datetime import timedelta

import numpy as np

from evaluation.usv_fusion.simdata import EPOCH, simulate
from services.usv_fusion.config import FusionSettings
from services.usv_fusion.service import FusionService
from shared.bus.delivery import decode
from shared.contracts import topics
from shared.contracts.usv import LidarScanHeader, encode_scan

logger = logging.getLogger(__name__)

SEED0 = 990_000
GOAL_PAIRS_PER_S = 40.0
KEYS = (
    "pairs_per_s",
    "mean_ms",
    "p95_ms",
    "pairs_per_cpu_s",
    "cpu_ms_per_pair",
    "pairs",
    "reports",
    "obstacles_per_report",
    "scene_obstacles",
    "goal_pairs_per_s",
    "meets_goal",
    "paper_fps",
    "machine",
    "quick",
)
"""The keys of the JSON object this bench prints."""


def _messages(scenes: int, obstacles: tuple[int, int]) -> list[list[tuple[str, bytes]]]:
    """Per scene, the two encoded scan messages."""
    out = []
    for k in range(scenes):
        n = obstacles[0] + k % (obstacles[1] - obstacles[0] + 1)
        sim = simulate(SEED0 + k, ("calm", "slight", "choppy")[k % 3], n)
        out.append(
            [(topics.lidar_scans(v.header.asset, v.header.sensor), encode_scan(v.header, v.points)) for v in sim.views]
        )
    return out


def _retimed(payload: bytes, topic: str, shift_s: float) -> bytes:
    """The same scan message with its capture time moved (so every replayed pair is a new pair)."""
    delivery = decode(topic, payload, False, 0.0)
    assert isinstance(delivery.message, LidarScanHeader) and isinstance(delivery.data, np.ndarray)
    header = delivery.message.model_copy(
        update={"capture_time": delivery.message.capture_time + timedelta(seconds=shift_s)}
    )
    return encode_scan(header, delivery.data)


def run(scenes: int, rounds: int, obstacles: tuple[int, int]) -> dict[str, object]:
    """Replay ``scenes`` pairs ``rounds`` times through the service; pairs per second and latency."""
    service = FusionService(FusionSettings(threads=1), wall=EPOCH.timestamp)  # replayed from the sim's epoch on
    messages = _messages(scenes, obstacles)
    replay = [
        [(topic, _retimed(payload, topic, r * 1000.0 + k)) for topic, payload in pair]
        for r in range(rounds + 1)
        for k, pair in enumerate(messages)
    ]
    warm, timed = replay[:scenes], replay[scenes:]
    for pair in warm:
        for topic, payload in pair:
            d = decode(topic, payload, False, 0.0)
            service.handle_scan(d.message, d.data)  # type: ignore[arg-type]
    latencies = []
    reports = 0
    obstacles_found = 0
    start = time.perf_counter()
    cpu_start = time.process_time()
    for pair in timed:
        t0 = time.perf_counter()
        for topic, payload in pair:
            d = decode(topic, payload, False, 0.0)
            for _, report in service.handle_scan(d.message, d.data):  # type: ignore[arg-type]
                report.to_json()
                reports += 1
                obstacles_found += len(report.obstacles)
        latencies.append((time.perf_counter() - t0) * 1000.0)
    elapsed = time.perf_counter() - start
    cpu = time.process_time() - cpu_start
    pairs_per_s = len(timed) / elapsed
    return {
        "pairs_per_s": round(pairs_per_s, 1),
        "mean_ms": round(float(np.mean(latencies)), 2),
        "p95_ms": round(float(np.percentile(latencies, 95)), 2),
        "pairs_per_cpu_s": round(len(timed) / cpu, 1),
        "cpu_ms_per_pair": round(cpu / len(timed) * 1000, 2),
        "pairs": len(timed),
        "reports": reports,
        "obstacles_per_report": round(obstacles_found / max(reports, 1), 2),
        "scene_obstacles": list(obstacles),
        "goal_pairs_per_s": GOAL_PAIRS_PER_S,
        "meets_goal": pairs_per_s >= GOAL_PAIRS_PER_S,
        "paper_fps": 38.2,
        "machine": f"{platform.machine()} {os.cpu_count()} cpu, load average {os.getloadavg()[0]:.1f}",
    }


def main() -> None:
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", type=int, default=12)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--obstacles", default="12:20", help="MIN:MAX obstacles per scene")
    parser.add_argument("--quick", action="store_true", help="2 scenes, 1 round (for the test suite)")
    args = parser.parse_args()
    low, _, high = args.obstacles.partition(":")
    logging.basicConfig(level=logging.WARNING)
    scenes, rounds = (2, 1) if args.quick else (args.scenes, args.rounds)
    result = run(scenes, rounds, (int(low), int(high or low)))
    result["quick"] = args.quick
    print(json.dumps(result))


if __name__ == "__main__":
    main()
