"""Scoring definitions and the evaluation run (a couple of pairs), its JSON and its report."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from evaluation.usv_fusion.evaluate import BIN_NAMES, METHODS, EvalSettings, evaluate, summary_json
from evaluation.usv_fusion.report import write_report
from evaluation.usv_fusion.scoring import detectable, score_detections
from evaluation.usv_fusion.simdata import SimPair
from services.usv_fusion.boxes import Box
from services.usv_fusion.pipeline import FusedObstacle


def _det(x: float, y: float) -> FusedObstacle:
    return FusedObstacle(Box(np.array([x, y, 1.0]), 2.0, 1.0, 1.0, None), ("usv_a",), 0.9, 10, {"usv_a": 10})


def test_rates_follow_their_definitions(calm_pair: SimPair) -> None:
    seen = [o for o in calm_pair.obstacles if detectable(o)]
    unseen = [o for o in calm_pair.obstacles if max(o.points.values()) == 0]
    dets = [_det(*o.center_enu[:2]) for o in seen[1:]]
    dets.append(_det(seen[1].center_enu[0] + 0.3, seen[1].center_enu[1]))  # a second detection of one obstacle
    dets.append(_det(500.0, 500.0))  # nothing there
    if unseen:
        dets.append(_det(*unseen[0].center_enu[:2]))  # a real object, but not in the reference set
    counts = score_detections(dets, calm_pair)
    assert counts.detectable == len(seen) and counts.hits == len(seen) - 1
    assert counts.miss_detection_rate == 1 / len(seen)
    assert counts.kinds == {"duplicate": 1, "other": 1}
    assert counts.ignored == (1 if unseen else 0)
    assert counts.false_alarm_rate == 2 / (len(dets) - counts.ignored)


def test_evaluation_runs_every_method_and_writes_its_report(tmp_path: Path) -> None:
    output = evaluate(EvalSettings(pairs=2, close_pairs=1, ablation_dir=None, progress=False))
    summary = summary_json(output.tables)
    json.dumps(summary)
    for m in METHODS:
        assert set(summary[m.name]) == {"miss_detection_rate", "false_alarm_rate"}
    assert set(summary["matching"]) == set(BIN_NAMES)
    assert all(set(v) == {"precision", "accuracy"} for v in summary["matching"].values())
    assert summary["fps"] > 0 and "miss_detection_rate<=0.0615" in summary["goals"]
    path = write_report(output, tmp_path)
    text = path.read_text()
    assert "| ours |" in text and "kdec_meanshift" in text
    assert (tmp_path / "detection_rates.png").stat().st_size > 1000 and (tmp_path / "scene.png").is_file()
