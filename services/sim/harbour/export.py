"""Export of simulated scan pairs: PCD per scan with per-point obstacle ids, poses and ground truth as JSON lines."""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from tqdm import tqdm

from services.sim.harbour.config import HarbourConfig
from services.sim.harbour.labels import FIRST_OBSTACLE_ID, LAND, USV_IDS, WATER
from services.sim.harbour.world import HarbourWorld
from shared.pointcloud import write_point_cloud

logger = logging.getLogger(__name__)

PAIRS_FILE = "pairs.jsonl"
SCENE_FILE = "scene.json"
SCANS_DIR = "scans"


@dataclass(frozen=True)
class ExportSummary:
    """What an export wrote."""

    out_dir: Path
    pairs: int
    scans: int
    points: int


def export_scans(
    out_dir: str | Path,
    seed: int,
    n_pairs: int,
    *,
    config: HarbourConfig | None = None,
    interval_s: float = 0.1,
    new_scene_per_pair: bool = False,
    start_time_unix: float = 1_700_000_000.0,
    encoding: Literal["binary", "ascii"] = "binary",
    progress: bool = True,
    threads: int = 1,
) -> ExportSummary:
    """Write ``n_pairs`` scan pairs of the harbour drawn from ``seed`` under ``out_dir``.

    By default one scene is followed in time (pair i at i x ``interval_s``); with ``new_scene_per_pair``
    pair i is a new scene drawn from ``seed + i`` at t = 0. Files: ``scans/{pair:06d}_{usv}.pcd`` (sensor
    frame, fields x y z intensity obstacle_id), ``pairs.jsonl`` (one line per pair: both scans' true and
    reported poses, mounting and file, and every object's box, WGS84 position and points per USV) and
    ``scene.json`` (seed, configuration and label legend).
    """
    if n_pairs < 0 or interval_s <= 0:
        raise ValueError("n_pairs must be >= 0 and interval_s > 0")
    cfg = config if config is not None else HarbourConfig()
    root = Path(out_dir)
    (root / SCANS_DIR).mkdir(parents=True, exist_ok=True)
    _write_scene(root / SCENE_FILE, cfg, seed, n_pairs, interval_s, new_scene_per_pair, start_time_unix)
    world = HarbourWorld(cfg, seed, threads=threads)
    points = 0
    with (root / PAIRS_FILE).open("w", encoding="utf-8") as lines:
        for i in tqdm(range(n_pairs), desc="harbour export", unit="pair", disable=not progress):
            if new_scene_per_pair:
                pair = HarbourWorld(cfg, seed + i, threads=threads).pair(0.0, index=i)
            else:
                pair = world.pair(round(i * interval_s, 3), index=i)
            record = pair.record()
            for scan, scan_record in zip(pair.scans, record["scans"], strict=True):
                name = f"{SCANS_DIR}/{i:06d}_{scan.usv}.pcd"
                write_point_cloud(root / name, scan.cloud, encoding=encoding)
                scan_record["file"] = name
                scan_record["timestamp_unix"] = start_time_unix + scan.t_s
                points += len(scan.cloud)
            lines.write(json.dumps(record) + "\n")
    logger.info("exported %d scan pairs (%d points) to %s", n_pairs, points, root)
    return ExportSummary(out_dir=root, pairs=n_pairs, scans=2 * n_pairs, points=points)


def _write_scene(
    path: Path,
    config: HarbourConfig,
    seed: int,
    n_pairs: int,
    interval_s: float,
    new_scene_per_pair: bool,
    start_time_unix: float,
) -> None:
    names = [usv.name for usv in config.usvs]
    scene = {
        "seed": seed,
        "pairs": n_pairs,
        "interval_s": interval_s,
        "new_scene_per_pair": new_scene_per_pair,
        "start_time_unix": start_time_unix,
        "frames": {
            "enu": "local east-north-up at the origin (m)",
            "body": "x forward, y port, z up; origin at the waterline amidships",
            "sensor": "x forward, y left, z up; points of each PCD are in this frame",
            "heading": "compass degrees clockwise from north; pitch positive bow up; roll positive starboard down",
        },
        "labels": {
            str(WATER): "water (sea clutter)",
            str(LAND): "land (quay, coastline, pier, buildings)",
            str(USV_IDS[0]): names[0],
            str(USV_IDS[1]): names[1],
            f">={FIRST_OBSTACLE_ID}": "obstacles (buoys, small boats, vessels); see objects in pairs.jsonl",
        },
        "config": config.model_dump(mode="json"),
    }
    path.write_text(json.dumps(scene, indent=2) + "\n", encoding="utf-8")
