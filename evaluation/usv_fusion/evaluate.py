"""``inus eval usv``: the paper's tables on held-out simulated harbour scenes, ours and every baseline in one run.

Held-out scenes: seeds from :data:`EVAL_SEED0` (detection; default USV separation 15-60 m, 4-20 obstacles,
sea states in turn) and from :data:`CLOSE_SEED0` (matching only; USVs 5-30 m apart, so that the partner is
also seen with more than 130 points). Training uses seeds below 100,000 (``training.usv_fusion``).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from evaluation.usv_fusion.scoring import (
    DetectionCounts,
    MatchCounts,
    misalignment,
    score_detections,
    score_matching,
    target_truth,
)
from evaluation.usv_fusion.simdata import SimPair, simulate
from services.sim.harbour import POINT_BINS, HarbourConfig
from services.sim.harbour.config import SceneConfig
from services.usv_fusion.config import DEFAULT_MODEL, ClusterMethod, FusionMode, PipelineConfig
from services.usv_fusion.frames import place
from services.usv_fusion.matcher import OnnxMatcher
from services.usv_fusion.pipeline import FusionPipeline, FusionResult
from services.usv_fusion.targets import ViewTargets, find_partner, segment

logger = logging.getLogger(__name__)

EVAL_SEED0 = 900_000
CLOSE_SEED0 = 950_000
SEA_STATES = ("calm", "slight", "choppy")
BIN_NAMES = tuple(name for name, _ in POINT_BINS)
GOALS = {"miss_detection_rate": 0.0615, "false_alarm_rate": 0.0294, "fewer_misses_than_single": 0.1469}
MATCH_GOALS = {"precision": 0.95, "accuracy": 0.98}
DENSE_BINS = ("130<n<=200", "n>200")


@dataclass(frozen=True)
class Method:
    """One row of the detection table: a fusion mode and a clustering method."""

    name: str
    mode: FusionMode
    cluster: ClusterMethod
    description: str

    @property
    def single(self) -> bool:
        """Whether it uses one USV's view (scored for each USV of the pair)."""
        return self.mode in (FusionMode.SINGLE_A, FusionMode.SINGLE_B)


METHODS = (
    Method("ours", FusionMode.PARTNER, ClusterMethod.BEV, "MGNN-DANet partner match + ICP, dual-view clustering"),
    Method("single_usv", FusionMode.SINGLE_A, ClusterMethod.BEV, "one USV's view, same pipeline otherwise"),
    Method("gnss_fusion", FusionMode.GNSS, ClusterMethod.BEV, "dual view under the reported GNSS poses only"),
    Method("gnss_icp_fusion", FusionMode.GNSS_ICP, ClusterMethod.BEV, "dual view, GNSS poses refined by ICP"),
    Method("fpfh_ransac", FusionMode.FPFH_RANSAC, ClusterMethod.BEV, "dual view registered by FPFH + RANSAC + ICP"),
    Method("ecanr_euclidean", FusionMode.SINGLE_A, ClusterMethod.EUCLIDEAN, "one view, 3D Euclidean (adaptive radius)"),
    Method("pdbs_dbscan", FusionMode.SINGLE_A, ClusterMethod.DBSCAN, "one view, DBSCAN"),
    Method("gc_graph", FusionMode.SINGLE_A, ClusterMethod.GRAPH, "one view, MST graph cut"),
    Method("kdec_meanshift", FusionMode.SINGLE_A, ClusterMethod.MEANSHIFT, "one view, mean shift"),
)


@dataclass(frozen=True)
class EvalSettings:
    """What to evaluate."""

    pairs: int = 150
    close_pairs: int = 60
    seed0: int = EVAL_SEED0
    close_seed0: int = CLOSE_SEED0
    model: Path = DEFAULT_MODEL
    ablation_dir: Path | None = DEFAULT_MODEL.parent
    methods: tuple[str, ...] = tuple(m.name for m in METHODS)
    progress: bool = True


def scene(seed: int, seed0: int) -> tuple[str, int]:
    """Sea state and obstacle count of an evaluation seed (sea states in turn, 4-20 obstacles)."""
    rng = np.random.default_rng([seed, 11])
    return SEA_STATES[(seed - seed0) % 3], int(rng.integers(4, 21))


def ablation_models(directory: Path | None) -> dict[int, Path]:
    """``mgnn_danet_k{k}.onnx`` files for k = 0..4 found in ``directory``."""
    if directory is None:
        return {}
    return {k: directory / f"mgnn_danet_k{k}.onnx" for k in range(5) if (directory / f"mgnn_danet_k{k}.onnx").is_file()}


@dataclass
class _Tally:
    detection: dict[str, DetectionCounts] = field(default_factory=dict)
    misalign: dict[str, list[float]] = field(default_factory=dict)
    matching: dict[str, dict[str, MatchCounts]] = field(default_factory=lambda: {"network": {}, "gated": {}})
    ablation: dict[int, dict[str, MatchCounts]] = field(default_factory=dict)
    node_moves: dict[int, list[float]] = field(default_factory=dict)
    ours_ms: list[float] = field(default_factory=list)
    corrections: dict[str, int] = field(default_factory=dict)
    example: tuple[SimPair, FusionResult] | None = None


@dataclass(frozen=True)
class EvalOutput:
    """The tables (JSON-ready) and one scene with our result, for the report's picture."""

    tables: dict[str, Any]
    example: tuple[SimPair, FusionResult] | None


def _add_bins(into: dict[str, MatchCounts], counts: dict[str, MatchCounts]) -> None:
    for name, c in counts.items():
        into.setdefault(name, MatchCounts()).add(c)


def _pipelines(methods: list[Method], matcher: OnnxMatcher) -> dict[str, tuple[FusionPipeline, FusionPipeline | None]]:
    out: dict[str, tuple[FusionPipeline, FusionPipeline | None]] = {}
    for m in methods:
        first = FusionPipeline(PipelineConfig(mode=m.mode, cluster=m.cluster), matcher)
        second = (
            FusionPipeline(PipelineConfig(mode=FusionMode.SINGLE_B, cluster=m.cluster), matcher) if m.single else None
        )
        out[m.name] = (first, second)
    return out


def _match_views(result: FusionResult, sim: SimPair, tally: _Tally) -> None:
    for k, t in enumerate(result.targets):
        truth = target_truth(t, sim.labels[k], sim.usv_ids[1 - k])
        _add_bins(tally.matching["network"], score_matching(t, truth, gated=False))
        _add_bins(tally.matching["gated"], score_matching(t, truth, gated=True))


def _ablate(sim: SimPair, config: PipelineConfig, matchers: dict[int, OnnxMatcher], tally: _Tally) -> None:
    placements = [place(v.header.pose, v.header.sensor_height_m, sim.frame) for v in sim.views]
    for k, view in enumerate(sim.views):
        seg = segment(view.points, placements[k], config)
        if len(seg.sizes) == 0:
            continue
        for nodes, matcher in matchers.items():
            cls = matcher.classify(seg.inputs)
            t = ViewTargets(view.usv, placements[k], seg.filtered, seg.labels, seg.sizes, seg.centres, cls)
            t = find_partner(t, placements[1 - k].position, config)
            truth = target_truth(t, sim.labels[k], sim.usv_ids[1 - k])
            _add_bins(tally.ablation.setdefault(nodes, {}), score_matching(t, truth, gated=False))
            if cls.nodes.shape[1]:
                tally.node_moves.setdefault(nodes, []).extend(np.linalg.norm(cls.nodes, axis=-1).mean(axis=1).tolist())


def evaluate(settings: EvalSettings) -> EvalOutput:
    """Run every method on the held-out scenes and return the tables (see :func:`summary_json`)."""
    matcher = OnnxMatcher(settings.model)
    methods = [m for m in METHODS if m.name in settings.methods]
    if not any(m.name == "ours" for m in methods):
        methods.insert(0, METHODS[0])
    pipelines = _pipelines(methods, matcher)
    matchers = {k: OnnxMatcher(p) for k, p in ablation_models(settings.ablation_dir).items()}
    tally = _Tally()
    began = time.monotonic()
    jobs = [(settings.seed0 + i, False) for i in range(settings.pairs)]
    jobs += [(settings.close_seed0 + i, True) for i in range(settings.close_pairs)]
    close_config = HarbourConfig(scene=SceneConfig(usv_separation_m=(5.0, 30.0)))
    for seed, close in tqdm(jobs, desc="eval usv", unit="pair", disable=not settings.progress):
        sea, n_obstacles = scene(seed, settings.close_seed0 if close else settings.seed0)
        sim = simulate(seed, sea, n_obstacles, config=close_config if close else None)
        ours = pipelines["ours"][0].run(sim.views, sim.frame)
        _match_views(ours, sim, tally)
        if matchers:
            _ablate(sim, pipelines["ours"][0].config, matchers, tally)
        if close:
            continue
        tally.ours_ms.append(ours.timings_ms["total"])
        how = ours.correction.source + ("+icp" if ours.correction.icp else "")
        tally.corrections[how] = tally.corrections.get(how, 0) + 1
        if tally.example is None:
            tally.example = (sim, ours)
        for m in methods:
            first, second = pipelines[m.name]
            results = [ours] if m.name == "ours" else [first.run(sim.views, sim.frame)]
            if second is not None:
                results.append(second.run(sim.views, sim.frame))
            counts = tally.detection.setdefault(m.name, DetectionCounts())
            for result in results:
                counts.add(score_detections(result.detections, sim))
            if not m.single:
                tally.misalign.setdefault(m.name, []).append(misalignment(results[0], sim))
    return EvalOutput(_tables(tally, methods, settings, matcher, time.monotonic() - began), tally.example)


def _rate(value: float) -> float | None:
    return None if math.isnan(value) else round(value, 4)


def _bins(counts: dict[str, MatchCounts]) -> dict[str, dict[str, Any]]:
    out = {}
    for name in BIN_NAMES:
        c = counts.get(name, MatchCounts())
        out[name] = {
            "precision": _rate(c.precision),
            "accuracy": _rate(c.accuracy),
            "recall": _rate(c.recall),
            "targets": c.targets,
            "partners": c.partners,
        }
    return out


def _overall(counts: dict[str, MatchCounts]) -> MatchCounts:
    total = MatchCounts()
    for c in counts.values():
        total.add(c)
    return total


def _tables(
    tally: _Tally, methods: list[Method], settings: EvalSettings, matcher: OnnxMatcher, seconds: float
) -> dict[str, Any]:
    detection = {}
    for m in methods:
        c = tally.detection.get(m.name, DetectionCounts())
        errors = [e for e in tally.misalign.get(m.name, []) if not math.isnan(e)]
        detection[m.name] = {
            "miss_detection_rate": _rate(c.miss_detection_rate),
            "false_alarm_rate": _rate(c.false_alarm_rate),
            "detectable": c.detectable,
            "hits": c.hits,
            "detections": c.detections,
            "false_alarms": c.false_alarms,
            "ignored": c.ignored,
            "false_alarm_kinds": dict(sorted(c.kinds.items())),
            "views_per_pair": 2 if m.single else 1,
            "misalignment_m": {"mean": round(float(np.mean(errors)), 3), "median": round(float(np.median(errors)), 3)}
            if errors
            else None,
            "description": m.description,
        }
    ablation = {}
    for k in sorted(tally.ablation):
        total = _overall(tally.ablation[k])
        moves = tally.node_moves.get(k)
        ablation[f"k={k}"] = {
            "precision": _rate(total.precision),
            "accuracy": _rate(total.accuracy),
            "mu_v_m": round(float(np.mean(moves)), 4) if moves else None,
            "by_bin": _bins(tally.ablation[k]),
        }
    ms = np.asarray(tally.ours_ms) if tally.ours_ms else np.asarray([float("nan")])
    result: dict[str, Any] = {
        "detection": detection,
        "matching": _bins(tally.matching["network"]),
        "matching_gated": _bins(tally.matching["gated"]),
        "ablation": ablation,
        "fps": {
            "pairs_per_s": round(1000.0 / float(np.mean(ms)), 1),
            "mean_ms": round(float(np.mean(ms)), 2),
            "p95_ms": round(float(np.percentile(ms, 95)), 2),
            "note": "pipeline wall time per pair, one process, onnxruntime on one thread (simulation excluded)",
        },
        "corrections": tally.corrections,
        "setup": {
            "pairs": settings.pairs,
            "close_pairs": settings.close_pairs,
            "seeds": [settings.seed0, settings.seed0 + settings.pairs - 1],
            "close_seeds": [settings.close_seed0, settings.close_seed0 + settings.close_pairs - 1],
            "model": str(settings.model),
            "virtual_nodes": matcher.virtual_nodes,
            "seconds": round(seconds, 1),
        },
    }
    result["goals"] = _goals(result)
    return result


def _goals(result: dict[str, Any]) -> dict[str, Any]:
    det = result["detection"]
    ours = det["ours"]
    out: dict[str, Any] = {}
    mdr, far = ours["miss_detection_rate"], ours["false_alarm_rate"]
    out["miss_detection_rate<=0.0615"] = mdr is not None and mdr <= GOALS["miss_detection_rate"]
    out["false_alarm_rate<=0.0294"] = far is not None and far <= GOALS["false_alarm_rate"]
    single = det.get("single_usv")
    if single and single["miss_detection_rate"]:
        relative = 1.0 - mdr / single["miss_detection_rate"]
        out["fewer_misses_than_single_relative"] = round(relative, 4)
        out["fewer_misses_than_single_points"] = round(single["miss_detection_rate"] - mdr, 4)
        out["fewer_misses_than_single>=14.69%"] = relative >= GOALS["fewer_misses_than_single"]
    others = [d for name, d in det.items() if name != "ours"]
    out["better_than_every_baseline_mdr"] = all(
        mdr is not None and mdr < (d["miss_detection_rate"] or 1) for d in others
    )
    out["better_than_every_baseline_far"] = all(far is not None and far < d["false_alarm_rate"] for d in others)
    for name in DENSE_BINS:
        row = result["matching"][name]
        out[f"matching_precision_{name}>=0.95"] = (
            row["precision"] is not None and row["precision"] >= MATCH_GOALS["precision"]
        )
        out[f"matching_accuracy_{name}>=0.98"] = (
            row["accuracy"] is not None and row["accuracy"] >= MATCH_GOALS["accuracy"]
        )
    return out


def summary_json(result: dict[str, Any]) -> dict[str, Any]:
    """The ``--json`` object: ``ours`` and each baseline -> rates, ``matching`` by bin, and the rest."""
    out: dict[str, Any] = {
        name: {"miss_detection_rate": row["miss_detection_rate"], "false_alarm_rate": row["false_alarm_rate"]}
        for name, row in result["detection"].items()
    }
    out["matching"] = {
        name: {"precision": row["precision"], "accuracy": row["accuracy"]} for name, row in result["matching"].items()
    }
    out["matching_gated"] = {
        name: {"precision": row["precision"], "accuracy": row["accuracy"]}
        for name, row in result["matching_gated"].items()
    }
    out["ablation"] = {
        k: {kk: v[kk] for kk in ("precision", "accuracy", "mu_v_m")} for k, v in result["ablation"].items()
    }
    out["fps"] = result["fps"]["pairs_per_s"]
    out["goals"] = result["goals"]
    out["setup"] = result["setup"]
    return out
