"""Localization benchmark: ground fixes per second for one batch of pixels (flat ground, with and without
error estimates, and on a height grid). Rates use the fastest of ``REPEATS`` runs; ``fixes_per_s_median``
shows how much a shared machine slowed the others.

Run: .venv/bin/python -m bench.localization   (prints one JSON object on its last line)
"""

from __future__ import annotations

import json
import logging
import statistics
import time
from collections.abc import Callable

import numpy as np

from shared.geometry.camera import Distortion, Intrinsics
from shared.geometry.geodesy import LocalOrigin, geodetic_to_ned
from shared.geometry.ground import pixels_to_ground
from shared.geometry.projection import CameraPose
from shared.geometry.rotation import Attitude
from shared.geometry.surface import EllipsoidHeight, HeightGrid
from shared.geometry.uncertainty import ErrorModel, localize

logger = logging.getLogger(__name__)

BATCH = 100_000
UNCERTAINTY_BATCH = 10_000
REPEATS = 7
LAT0, LON0, H_GROUND = 59.91, 10.75, 40.0


def _scene() -> tuple[CameraPose, Intrinsics, np.ndarray]:
    intr = Intrinsics.from_hfov(1920, 1080, 62.0, Distortion(k1=-0.21, k2=0.06, k3=-0.008, p1=0.0009, p2=-0.0006))
    pose = CameraPose.from_platform(
        LAT0, LON0, H_GROUND + 100.0, Attitude(35.0, 3.0, -4.0), Attitude(10.0, -45.0, 0.0), "heading"
    )
    rng = np.random.default_rng(0)
    pixels = np.column_stack([rng.uniform(0, 1919, BATCH), rng.uniform(0, 1079, BATCH)])
    return pose, intr, pixels


def _hills() -> HeightGrid:
    dlat, dlon = 1e-4, 2e-4
    rows = cols = 200
    lat0, lon0 = LAT0 - rows / 2 * dlat, LON0 - cols / 2 * dlon
    la, lo = np.meshgrid(lat0 + np.arange(rows) * dlat, lon0 + np.arange(cols) * dlon, indexing="ij")
    ned = geodetic_to_ned(la.ravel(), lo.ravel(), np.zeros(la.size), LocalOrigin(LAT0, LON0, 0.0))
    h = H_GROUND + 10.0 * np.sin(ned[:, 1] / 70.0) * np.cos(ned[:, 0] / 55.0)
    return HeightGrid(h.reshape(rows, cols), lat0, lon0, dlat, dlon)


def _timings(fn: Callable[[], object]) -> tuple[float, float]:
    """(fastest, median) wall time of ``REPEATS`` calls after a warm-up; the fastest is the least disturbed
    by other work on a shared machine."""
    fn()
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def measure_fixes_per_s() -> dict[str, float]:
    """Flat ground (constant ellipsoidal height), distortion on, one pose, a batch of 100,000 pixels."""
    pose, intr, pixels = _scene()
    surface = EllipsoidHeight(H_GROUND)
    fix = pixels_to_ground(pose, intr, pixels, surface)
    fastest, median = _timings(lambda: pixels_to_ground(pose, intr, pixels, surface))
    return {
        "fixes_per_s": BATCH / fastest,
        "fixes_per_s_median": BATCH / median,
        "fixes_valid_fraction": float(fix.valid.mean()),
    }


def measure_fixes_with_uncertainty_per_s() -> dict[str, float]:
    """Fixes with CE90/LE90 and error ellipse (20 extra ray casts each) on flat ground."""
    pose, intr, pixels = _scene()
    px = pixels[:UNCERTAINTY_BATCH]
    surface = EllipsoidHeight(H_GROUND)
    model = ErrorModel(sigma_time_s=0.02, sigma_surface_m=0.5, velocity_ned_mps=(8.0, 3.0, 0.0))
    fastest, _ = _timings(lambda: localize(pose, intr, px, surface, model))
    return {"fixes_with_uncertainty_per_s": UNCERTAINTY_BATCH / fastest}


def measure_dem_fixes_per_s() -> dict[str, float]:
    """Height grid (11 m cells, +-10 m hills): march and refine, same batch."""
    pose, intr, pixels = _scene()
    grid = _hills()
    fastest, _ = _timings(lambda: pixels_to_ground(pose, intr, pixels, grid))
    return {"dem_fixes_per_s": BATCH / fastest}


def main() -> None:
    """Run every measurement and print them as one JSON object."""
    result: dict[str, float] = {}
    for measure in (measure_fixes_per_s, measure_fixes_with_uncertainty_per_s, measure_dem_fixes_per_s):
        result.update(measure())
    print(json.dumps({k: round(v, 4) for k, v in result.items()}))


if __name__ == "__main__":
    main()
