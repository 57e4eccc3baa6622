"""``inus georef`` on MISB ST 0601 streams made from the simulator's geometry: consistent, and perturbed.

Two simulated UAVs (the survey camera looking 60 degrees down, the orbiting one 35 degrees down) fly over
the simulated world's terrain. Each telemetry sample is written as an ST 0601 packet whose frame centre,
corners, slant range and target width are what the sensor itself would report, computed from the
camera's true view by forward projection onto the terrain (``services.sim.world.footprint``), not by
localization's ray cast. ``inus georef`` then places the same image points with the platform's pose
conventions from the packet's platform heading/pitch/roll and sensor relative azimuth/elevation/roll.

Cases: ``consistent`` (the packet's angles are the true ones), ``attitude_noise`` (0.3 degrees of white
noise on the reported attitude, the footprint still the true one), ``azimuth_offset`` (2 degrees added to
the sensor's relative azimuth) and ``azimuth_sign`` (the relative azimuth written with the wrong sign, a
convention error). For each, with the DEM as the ground (``--dem``) and with ``--ground reported``: the
median and maximum centre and corner distances as a percentage of the slant range, and the sensor's own
self-consistency (goal for ``consistent``: median under 1 %).

Run: .venv/bin/python -m bench.georef            (about a minute)
     .venv/bin/python -m bench.georef --quick    (fewer samples)
"""

from __future__ import annotations

import argparse
import io
import json
import logging
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from services.localization.georef_cli import run as georef  # noqa: E402
from services.sim.world.config import WorldConfig  # noqa: E402
from services.sim.world.export import DAY_EPOCH  # noqa: E402
from services.sim.world.footprint import sensor_view  # noqa: E402
from services.sim.world.presets import build_rig, resolve  # noqa: E402
from services.sim.world.rig import CameraSpec  # noqa: E402
from services.sim.world.scene import get_world  # noqa: E402
from services.sim.world.telemetry import TelemetryNoise, TelemetryStream, as_msl, to_contract  # noqa: E402
from shared.contracts.common import GimbalAttitude  # noqa: E402
from shared.contracts.telemetry import Telemetry  # noqa: E402
from shared.geometry.camera import CalibrationFile, save_calibration  # noqa: E402
from shared.geometry.surface import HeightGrid  # noqa: E402
from shared.protocols.klv_telemetry import telemetry_to_local_set  # noqa: E402
from shared.protocols.st0601 import encode_local_set  # noqa: E402

logger = logging.getLogger("bench.georef")

CAMERAS = ("uav1/rgb", "uav2/rgb")
RATE_HZ = 5.0
Perturb = Callable[[Telemetry], Telemetry]


def _gimbal_yaw(change: Callable[[float], float]) -> Perturb:
    def perturb(sample: Telemetry) -> Telemetry:
        g = sample.gimbal
        assert g is not None
        moved = GimbalAttitude(yaw_deg=change(g.yaw_deg), pitch_deg=g.pitch_deg, roll_deg=g.roll_deg, frame=g.frame)
        return sample.model_copy(update={"gimbal": moved})

    return perturb


CASES: dict[str, tuple[TelemetryNoise, Perturb | None]] = {
    "consistent": (TelemetryNoise(rate_hz=RATE_HZ), None),
    "attitude_noise": (TelemetryNoise(rate_hz=RATE_HZ, attitude_sigma_deg=0.3), None),
    "azimuth_offset": (TelemetryNoise(rate_hz=RATE_HZ), _gimbal_yaw(lambda yaw: yaw + 2.0)),
    "azimuth_sign": (TelemetryNoise(rate_hz=RATE_HZ), _gimbal_yaw(lambda yaw: -yaw)),
}
GROUNDS = ("dem", "reported")
KEYS = (
    *(f"{case}_samples" for case in CASES),
    *(
        f"{case}_{ground}_{name}"
        for case in CASES
        for ground in GROUNDS
        for name in (
            "centre_median_pct",
            "centre_max_pct",
            "corner_median_pct",
            "corner_max_pct",
            "georeferenced",
            "self_consistency_median_m",
        )
    ),
    "goal_consistent_centre_median_pct",
    "quick",
)
"""The keys of the JSON object this bench prints."""


def write_stream(path: Path, seconds: float, noise: TelemetryNoise, perturb: Perturb | None) -> int:
    """An ST 0601 file of both cameras' flights (one after the other); returns the packets written."""
    world = get_world(WorldConfig())
    n_geoid = world.cfg.geoid_undulation_m
    count = 0
    with path.open("wb") as out:
        for key in CAMERAS:
            cam = resolve(key)
            rig = build_rig(world, cam, seed=3)
            stream = TelemetryStream(rig, noise, seed=3)
            for k in range(round(seconds * RATE_HZ)):
                s = stream.sample(k)
                view = rig.view_at(s.t_true)
                reported = as_msl(to_contract(s, "uav", DAY_EPOCH), n_geoid)
                if perturb is not None:
                    reported = perturb(reported)
                looks = sensor_view(view.pose, view.intrinsics, world.ground).contract_fields(n_geoid)
                out.write(encode_local_set(telemetry_to_local_set(reported.model_copy(update=looks))))
                count += 1
    return count


def measure(seconds: float) -> dict[str, float | int]:
    """Every case, with the DEM and with the reported ground."""
    world = get_world(WorldConfig())
    assert isinstance(world.ground, HeightGrid)
    spec = resolve(CAMERAS[0]).spec
    results: dict[str, float | int] = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        dem = folder / "dem.npz"
        world.ground.save_npz(dem)
        calibration = _calibration(folder, spec)
        for case, (noise, perturb) in CASES.items():
            path = folder / f"{case}.klv"
            results[f"{case}_samples"] = write_stream(path, seconds, noise, perturb)
            common = [str(path), "--json", "--size", f"{spec.width}x{spec.height}", "--calibration", str(calibration)]
            grounds = {
                "dem": ["--dem", str(dem), "--geoid-undulation", str(world.cfg.geoid_undulation_m)],
                "reported": ["--ground", "reported"],
            }
            for ground, options in grounds.items():
                summary = _summary(common + options)
                prefix = f"{case}_{ground}"
                for name in ("centre", "corner"):
                    stats = summary[f"{name}_fraction_of_slant_range"]
                    results[f"{prefix}_{name}_median_pct"] = round(100 * stats["median"], 4)
                    results[f"{prefix}_{name}_max_pct"] = round(100 * stats["max"], 4)
                results[f"{prefix}_georeferenced"] = summary["georeferenced"]
                consistency = summary["sensor_self_consistency_m"]
                results[f"{prefix}_self_consistency_median_m"] = round(consistency["median"], 4)
                logger.info("%s: %s", prefix, {k: v for k, v in results.items() if k.startswith(prefix)})
    results["goal_consistent_centre_median_pct"] = 1.0
    return results


def _calibration(folder: Path, spec: CameraSpec) -> Path:
    """The simulated camera's calibration file (its lens distortion matters at the corners)."""
    path = folder / "calibration.json"
    save_calibration(path, CalibrationFile.from_intrinsics(spec.intrinsics(), camera="uav/rgb"))
    return path


def _summary(argv: list[str]) -> dict[str, Any]:
    out, err = io.StringIO(), io.StringIO()
    code = georef(argv, out, err)
    if code not in (0, 1):
        raise RuntimeError(f"inus georef {' '.join(argv)} exited {code}: {err.getvalue()}")
    last = out.getvalue().strip().splitlines()[-1]
    summary: dict[str, Any] = json.loads(last)["summary"]
    return summary


def main(argv: list[str] | None = None) -> None:
    """Run the measurement and print one JSON object."""
    parser = argparse.ArgumentParser(prog="python -m bench.georef", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10 s of flight per camera instead of 60 s")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s", stream=sys.stderr)
    result = measure(10.0 if args.quick else 60.0)
    result["quick"] = bool(args.quick)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
