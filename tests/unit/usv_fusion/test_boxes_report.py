"""Oriented boxes and the ObstacleReport built from a result."""

from __future__ import annotations

import math
from datetime import UTC, datetime

import numpy as np

from services.usv_fusion.boxes import fit_box
from services.usv_fusion.frames import LocalFrame
from services.usv_fusion.pipeline import FusedObstacle, FusionResult
from services.usv_fusion.registration import IDENTITY
from services.usv_fusion.report import report_id, to_report


def _rectangle(heading_deg: float, length: float = 8.0, width: float = 2.0) -> np.ndarray:
    rng = np.random.default_rng(1)
    local = rng.uniform([-length / 2, -width / 2, 0.2], [length / 2, width / 2, 2.5], (400, 3))
    yaw = math.radians(90.0 - heading_deg)
    c, s = math.cos(yaw), math.sin(yaw)
    xy = local[:, :2] @ np.array([[c, s], [-s, c]])
    return np.column_stack([xy + np.array([50.0, -20.0]), local[:, 2]])


def test_box_size_and_heading() -> None:
    for heading in (10.0, 75.0, 130.0):
        box = fit_box(_rectangle(heading), water_m=0.2)
        assert abs(box.length - 8.0) < 0.3 and abs(box.width - 2.0) < 0.3
        assert box.heading_deg is not None
        diff = (box.heading_deg - heading) % 180.0
        assert min(diff, 180.0 - diff) < 2.0
        assert abs(box.centre[0] - 50.0) < 0.3 and abs(box.height - 2.5) < 0.2  # floating: from the water up


def test_round_objects_have_no_heading() -> None:
    rng = np.random.default_rng(2)
    angle = rng.uniform(0, 2 * np.pi, 200)
    xyz = np.column_stack([np.cos(angle), np.sin(angle), rng.uniform(0.2, 1.5, 200)])
    assert fit_box(xyz, water_m=0.2).heading_deg is None


def test_report_has_wgs84_positions_and_stable_ids() -> None:
    frame = LocalFrame(43.2951, 5.369, 0.0)
    box = fit_box(_rectangle(45.0), water_m=0.2)
    det = FusedObstacle(box, ("usv_a", "usv_b"), 0.9, 400, {"usv_a": 300, "usv_b": 100})
    result = FusionResult(frame, ("usv_a", "usv_b"), [det], (), (np.eye(4), np.eye(4)), IDENTITY)
    when = datetime(2024, 1, 1, tzinfo=UTC)
    report = to_report(result, "harbour", when, 12.5)
    ob = report.obstacles[0]
    back = frame.to_local(ob.position.lat, ob.position.lon, ob.position.alt_m)
    assert np.allclose(back, box.centre, atol=0.01)
    assert ob.seen_by == ["usv_a", "usv_b"] and ob.heading_deg is not None and 0 <= ob.heading_deg < 360
    assert report.id == report_id("harbour", when) == to_report(result, "harbour", when, 1.0).id
    assert report.id != report_id("harbour", datetime(2024, 1, 1, 0, 0, 1, tzinfo=UTC))
