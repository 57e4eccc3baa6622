"""Training data of MGNN-DANet: suspected targets of simulated harbour pairs, labelled, cached to disk.

Each seed gives one scene drawn with varied sea state, obstacle count and mix, USV separation and LiDAR;
both views go through the service's own preprocessing, clustering and feature code
(``services.usv_fusion.targets.segment``), so the network trains on exactly what it will see. A target's
class comes from the majority of its points' simulator labels. The simulated scans are cached under
``cache/scans/`` (one ``.npz`` per seed) and the targets cut from them under ``cache/<key>/``, the key a
hash of the preprocessing, clustering and feature settings, so a second run neither simulates nor cuts again.
"""

from __future__ import annotations

import hashlib
import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from evaluation.usv_fusion.scoring import target_classes
from evaluation.usv_fusion.simdata import simulate
from services.sim.harbour import HarbourConfig
from services.sim.harbour.config import SceneConfig
from services.sim.harbour.labels import ObjectKind
from services.usv_fusion.config import PipelineConfig
from services.usv_fusion.features import CONTEXT, N_POINTS
from services.usv_fusion.frames import LocalFrame, place
from services.usv_fusion.scan import View
from services.usv_fusion.targets import segment
from shared.contracts.usv import LidarScanHeader

logger = logging.getLogger(__name__)

SEA_STATES = ("calm", "slight", "choppy")
KIND_CODES = {ObjectKind.USV: 0, ObjectKind.BUOY: 1, ObjectKind.SMALL_BOAT: 2, ObjectKind.VESSEL: 3}
"""Kind of the majority object of a target (-1: land or water)."""
CLOSE_SEPARATION = (5.0, 30.0)
FEATURES_VERSION = 2
"""Bumped whenever the feature code changes, so that cached targets are cut again."""


@dataclass(frozen=True)
class SceneSpec:
    """How the scene of one seed is drawn."""

    seed: int
    sea_state: str
    n_obstacles: int
    kind_weights: tuple[float, float, float]
    close: bool
    lidar: str

    def config(self) -> HarbourConfig | None:
        """A harbour config with close USVs (dense partner views), or None for the default."""
        if not self.close:
            return None
        return HarbourConfig(scene=SceneConfig(usv_separation_m=CLOSE_SEPARATION))


def scene_spec(seed: int) -> SceneSpec:
    """The seeded scene variation of a training seed."""
    rng = np.random.default_rng([seed, 77])
    weights = rng.dirichlet([2.0, 2.0, 1.0])
    return SceneSpec(
        seed=seed,
        sea_state=SEA_STATES[int(rng.integers(0, 3))],
        n_obstacles=int(rng.integers(4, 21)),
        kind_weights=(float(weights[0]), float(weights[1]), float(weights[2])),
        close=bool(rng.random() < 0.35),
        lidar="vlp16" if rng.random() < 0.1 else "hdl32",
    )


def pair_targets(
    views: tuple[View, View],
    labels: tuple[NDArray[np.int32], NDArray[np.int32]],
    usv_ids: tuple[int, int],
    kinds: dict[int, int],
    config: PipelineConfig,
) -> dict[str, NDArray[np.generic]]:
    """Every suspected target of both views of a pair, with its inputs and labels."""
    frame = LocalFrame.between([v.header.pose for v in views])
    parts: dict[str, list[NDArray[np.generic]]] = {
        k: [] for k in ("points", "context", "cls", "n", "view", "label", "kind", "purity", "range")
    }
    for v, view in enumerate(views):
        placement = place(view.header.pose, view.header.sensor_height_m, frame)
        seg = segment(view.points, placement, config)
        n = len(seg.sizes)
        point_labels = labels[v][seg.filtered.index]
        cls, majority, purity = target_classes(seg.labels, point_labels, n, usv_ids[v], usv_ids[1 - v])
        parts["points"].append(seg.inputs.points)
        parts["context"].append(seg.inputs.context)
        parts["cls"].append(cls)
        parts["n"].append(seg.sizes)
        parts["view"].append(np.full(n, v, dtype=np.int64))
        parts["label"].append(majority)
        parts["kind"].append(np.array([kinds.get(int(m), -1) for m in majority], dtype=np.int64))
        parts["purity"].append(purity)
        parts["range"].append(np.hypot(*(seg.centres[:, :2] - placement.sensor_xy).T))
    return {k: np.concatenate(v) for k, v in parts.items()}


def cache_key(config: PipelineConfig) -> str:
    """Short hash of what the cached targets depend on (preprocessing, clustering and feature settings)."""
    parts = {name: getattr(config, name).model_dump(mode="json") for name in ("hull", "sea", "clustering")}
    text = json.dumps({**parts, "n_points": N_POINTS, "context": CONTEXT, "features": FEATURES_VERSION}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def _save(path: Path, arrays: dict[str, NDArray[np.generic]]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)  # type: ignore[arg-type]
    tmp.replace(path)


def load_scans(
    seed: int, cache_dir: Path
) -> tuple[tuple[View, View], tuple[NDArray[np.int32], NDArray[np.int32]], tuple[int, int], dict[int, int]]:
    """The two wire views of a training seed with their point labels, USV ids and object kinds (cached)."""
    path = cache_dir / "scans" / f"{seed}.npz"
    if not path.is_file():
        spec = scene_spec(seed)
        sim = simulate(
            seed,
            spec.sea_state,
            spec.n_obstacles,
            lidar=spec.lidar,
            kind_weights=spec.kind_weights,
            config=spec.config(),
        )
        kinds = np.array([[o.object_id, KIND_CODES[o.kind]] for o in sim.objects], dtype=np.int64)
        _save(
            path,
            {
                "header_a": np.frombuffer(sim.views[0].header.to_json(), dtype=np.uint8),
                "header_b": np.frombuffer(sim.views[1].header.to_json(), dtype=np.uint8),
                "points_a": sim.views[0].points,
                "points_b": sim.views[1].points,
                "labels_a": sim.labels[0],
                "labels_b": sim.labels[1],
                "usv_ids": np.asarray(sim.usv_ids, dtype=np.int64),
                "kinds": kinds,
            },
        )
    with np.load(path) as data:
        views = tuple(
            View(LidarScanHeader.from_json(data[f"header_{x}"].tobytes()), data[f"points_{x}"]) for x in ("a", "b")
        )
        labels = (data["labels_a"], data["labels_b"])
        usv_ids = (int(data["usv_ids"][0]), int(data["usv_ids"][1]))
        kind_of = {int(i): int(k) for i, k in data["kinds"]}
    return (views[0], views[1]), labels, usv_ids, kind_of


def load_seed(seed: int, cache_dir: Path, config: PipelineConfig) -> dict[str, NDArray[np.generic]]:
    """The targets of one seed: cut from its cached scans (simulated on first use), cached by pipeline key."""
    path = cache_dir / cache_key(config) / f"{seed}.npz"
    if path.is_file():
        with np.load(path) as data:
            return {k: data[k] for k in data.files}
    views, labels, usv_ids, kinds = load_scans(seed, cache_dir)
    out = pair_targets(views, labels, usv_ids, kinds, config)
    out["seed"] = np.full(len(out["cls"]), seed, dtype=np.int64)
    _save(path, out)
    return out


def load_targets(
    seeds: range | list[int], cache_dir: Path, config: PipelineConfig, *, progress: bool = True
) -> dict[str, NDArray[np.generic]]:
    """The targets of many seeds, concatenated."""
    parts = [load_seed(s, cache_dir, config) for s in tqdm(seeds, desc="targets", disable=not progress, unit="pair")]
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
