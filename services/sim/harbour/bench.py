"""LiDAR throughput of the simulated harbour: scans per second of one USV's rotating LiDAR on one core."""

from __future__ import annotations

import json
import logging
import time

from services.sim.harbour.config import HarbourConfig, LidarConfig, LidarModel, UsvConfig
from services.sim.harbour.world import HarbourWorld

logger = logging.getLogger(__name__)

_PERIOD_S = 0.1


def lidar_scans_per_s(
    beams: int = 32, azimuth_resolution_deg: float = 0.2, seconds: float = 3.0, seed: int = 0
) -> float:
    """Scans per second, as a live USV makes them: scene update, ray casting and returns, one thread.

    Both USVs scan in turn at 10 Hz scene time (16 beams: VLP-16 layout, 32 beams: HDL-32E layout).
    """
    model = {16: LidarModel.VLP16, 32: LidarModel.HDL32}.get(beams)
    if model is None:
        raise ValueError("beams must be 16 or 32")
    lidar = LidarConfig(model=model, azimuth_resolution_deg=azimuth_resolution_deg)
    config = HarbourConfig(usvs=(UsvConfig(name="usv_a", lidar=lidar), UsvConfig(name="usv_b", lidar=lidar)))
    world = HarbourWorld(config, seed, threads=1)
    world.scan(0, world.snapshot(0.0))
    scans = 0
    start = time.perf_counter()
    while True:
        t = (scans + 1) * _PERIOD_S
        world.scan(scans % 2, world.snapshot(t))
        scans += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return scans / elapsed


def main() -> None:
    """Print the figure as one JSON object."""
    print(json.dumps({"lidar_scans_per_s": round(lidar_scans_per_s(), 2)}))


if __name__ == "__main__":
    main()
