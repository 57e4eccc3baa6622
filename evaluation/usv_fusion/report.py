"""The evaluation's Markdown report with its PNG charts."""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from evaluation import plots
from evaluation.usv_fusion.evaluate import BIN_NAMES, GOALS, EvalOutput
from services.sim.harbour import ObjectTruth
from services.usv_fusion.frames import transform

logger = logging.getLogger(__name__)

PAPER_DETECTION = {
    "ours": (0.0615, 0.0294),
    "ECANR": (0.1745, 0.0215),
    "KDEC": (0.1514, 0.0256),
    "GC": (0.2084, 0.0183),
    "PDBS": (0.1403, 0.0247),
}
PAPER_MATCHING = {"precision": (0.8085, 0.9497, 0.9647, 0.9698), "accuracy": (0.9211, 0.9807, 0.9864, 0.9888)}


def _f(value: float | None, digits: int = 4) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def truth_corners(obj: ObjectTruth) -> np.ndarray:
    """(4, 2) horizontal corners of a ground-truth box."""
    yaw = math.radians(90.0 - obj.heading_deg)
    axis = np.array([math.cos(yaw), math.sin(yaw)])
    side = np.array([-axis[1], axis[0]])
    c = np.asarray(obj.center_enu[:2])
    hl, hw = obj.size[0] / 2, obj.size[1] / 2
    return np.array([c + a * hl * axis + b * hw * side for a, b in ((1, 1), (1, -1), (-1, -1), (-1, 1))])


def write_report(output: EvalOutput, out_dir: Path) -> Path:
    """Write ``report.md`` and its charts into ``out_dir``; returns the report's path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    t = output.tables
    det = t["detection"]
    names = list(det)
    plots.bars(
        out_dir / "detection_rates.png",
        "Miss-detection and false-alarm rates (held-out scenes)",
        names,
        {
            "miss-detection": [det[n]["miss_detection_rate"] for n in names],
            "false alarm": [det[n]["false_alarm_rate"] for n in names],
        },
    )
    plots.category_lines(
        out_dir / "matching_by_bin.png",
        "Partner matching by target point count (network alone, score >= 0.5)",
        list(BIN_NAMES),
        {
            "precision": [t["matching"][b]["precision"] for b in BIN_NAMES],
            "accuracy": [t["matching"][b]["accuracy"] for b in BIN_NAMES],
            "paper precision": list(PAPER_MATCHING["precision"]),
            "paper accuracy": list(PAPER_MATCHING["accuracy"]),
        },
    )
    if t["ablation"]:
        ks = list(t["ablation"])
        plots.category_lines(
            out_dir / "ablation.png",
            "Virtual nodes k: precision, accuracy, mean node movement muV (m)",
            ks,
            {
                "precision": [t["ablation"][k]["precision"] for k in ks],
                "accuracy": [t["ablation"][k]["accuracy"] for k in ks],
                "muV (m)": [t["ablation"][k]["mu_v_m"] for k in ks],
            },
        )
    if output.example is not None:
        sim, result = output.example
        pts = [transform(tg.filtered.xyz, m) for tg, m in zip(result.targets, result.view_transforms, strict=True)]
        plots.scene(
            out_dir / "scene.png",
            f"seed {sim.seed} ({sim.sea_state}): fused views",
            np.concatenate(pts) if pts else np.zeros((0, 3)),
            [truth_corners(o) for o in sim.obstacles if max(o.points.values(), default=0) > 0],
            [d.box.corners_xy() for d in result.detections],
            [np.asarray(u.center_enu) for u in sim.usvs],
        )
    path = out_dir / "report.md"
    path.write_text(_markdown(t), encoding="utf-8")
    return path


def _markdown(t: dict[str, Any]) -> str:
    setup = t["setup"]
    lines = [
        "# USV collaborative detection: evaluation on held-out simulated harbour scenes",
        "",
        f"Detection scenes: seeds {setup['seeds'][0]}-{setup['seeds'][1]} ({setup['pairs']} pairs); matching also on "
        f"{setup['close_pairs']} close-USV scenes (seeds {setup['close_seeds'][0]}-{setup['close_seeds'][1]}). "
        f"Model `{setup['model']}` (k = {setup['virtual_nodes']}). Run took {setup['seconds']} s.",
        "",
        "## Obstacle detection",
        "",
        "| method | miss-detection rate | false-alarm rate | detectable | hits | detections | false alarms (kinds) | "
        "B-to-A misalignment mean / median (m) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, row in t["detection"].items():
        kinds = ", ".join(f"{k} {v}" for k, v in row["false_alarm_kinds"].items()) or "-"
        mis = row["misalignment_m"]
        mis_text = f"{mis['mean']:.3f} / {mis['median']:.3f}" if mis else "-"
        lines.append(
            f"| {name} | {_f(row['miss_detection_rate'])} | {_f(row['false_alarm_rate'])} | {row['detectable']} | "
            f"{row['hits']} | {row['detections']} | {row['false_alarms']} ({kinds}) | {mis_text} |"
        )
    lines += [
        "",
        "Single-view methods are scored on each USV's view of every pair (twice the reference obstacles).",
        "Paper (real data): " + ", ".join(f"{k} {v[0]:.4f} / {v[1]:.4f}" for k, v in PAPER_DETECTION.items()) + ".",
        "",
        "![detection](detection_rates.png)",
        "",
        "## Goals",
        "",
        "| goal | met |",
        "|---|---|",
    ]
    lines += [f"| {k} | {v} |" for k, v in t["goals"].items()]
    lines += [
        "",
        f"Goal figures: miss-detection <= {GOALS['miss_detection_rate']}, false alarm <= {GOALS['false_alarm_rate']}, "
        f"misses at least {GOALS['fewer_misses_than_single'] * 100:.2f} % fewer than one USV alone (relative).",
        "",
        "## Partner matching by target point count",
        "",
        "| | " + " | ".join(BIN_NAMES) + " |",
        "|---|" + "---|" * len(BIN_NAMES),
    ]
    for table, label in (("matching", "network"), ("matching_gated", "pipeline (GNSS gate)")):
        for metric in ("precision", "accuracy", "recall"):
            lines.append(f"| {label} {metric} | " + " | ".join(_f(t[table][b][metric]) for b in BIN_NAMES) + " |")
    lines.append(
        "| targets (partners) | "
        + " | ".join(f"{t['matching'][b]['targets']} ({t['matching'][b]['partners']})" for b in BIN_NAMES)
        + " |"
    )
    lines += [
        "",
        "Paper (Guzhenkou) precision "
        + " / ".join(f"{v:.4f}" for v in PAPER_MATCHING["precision"])
        + ", accuracy "
        + " / ".join(f"{v:.4f}" for v in PAPER_MATCHING["accuracy"])
        + ".",
        "",
        "![matching](matching_by_bin.png)",
        "",
    ]
    if t["ablation"]:
        lines += [
            "## Virtual nodes (k = 0..4)",
            "",
            "| k | precision | accuracy | muV (m) | precision n>130 |",
            "|---|---|---|---|---|",
        ]
        for k, row in t["ablation"].items():
            dense = [row["by_bin"][b] for b in ("130<n<=200", "n>200")]
            tp_precision = " / ".join(_f(d["precision"]) for d in dense)
            lines.append(
                f"| {k} | {_f(row['precision'])} | {_f(row['accuracy'])} | {_f(row['mu_v_m'])} | {tp_precision} |"
            )
        lines += ["", "![ablation](ablation.png)", ""]
    fps = t["fps"]
    lines += [
        "## Speed",
        "",
        f"Ours: {fps['pairs_per_s']} pairs/s ({fps['mean_ms']} ms mean, {fps['p95_ms']} ms p95; {fps['note']}).",
        "",
        "Pose corrections used: " + ", ".join(f"{k} {v}" for k, v in sorted(t["corrections"].items())) + ".",
        "",
        "![scene](scene.png)",
        "",
    ]
    return "\n".join(lines)
