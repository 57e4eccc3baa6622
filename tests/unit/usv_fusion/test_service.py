"""The service's handler: corrupt scans refused and counted, pairs fused into reports."""

from __future__ import annotations

from datetime import timedelta

import numpy as np
import pytest

from evaluation.usv_fusion.simdata import EPOCH, SimPair
from services.usv_fusion.config import FusionSettings
from services.usv_fusion.matcher import OnnxMatcher
from services.usv_fusion.preprocess import CorruptScan
from services.usv_fusion.service import FusionService
from shared.contracts import topics


@pytest.fixture
def service(matcher: OnnxMatcher) -> FusionService:
    # the simulated scans are captured from the simulation's epoch on: the staleness budget counts from there
    return FusionService(FusionSettings(groups={"harbour": ("usv_a", "usv_b")}), matcher, wall=EPOCH.timestamp)


def test_a_pair_of_scans_gives_a_report(service: FusionService, calm_pair: SimPair) -> None:
    a, b = calm_pair.views
    assert service.handle_scan(a.header, a.points) == []
    out = service.handle_scan(b.header, b.points)
    assert len(out) == 1
    topic, report = out[0]
    assert topic == topics.obstacles("harbour") and report.usvs == ["usv_a", "usv_b"]
    assert report.obstacles and report.processing_ms is not None and report.processing_ms > 0
    assert all(0 <= o.confidence <= 1 and o.seen_by for o in report.obstacles)
    assert any(len(o.seen_by) == 2 for o in report.obstacles)


@pytest.mark.parametrize("damage", ["nan", "inf", "empty"])
def test_corrupt_scans_are_refused_and_counted(damage: str, service: FusionService, calm_pair: SimPair) -> None:
    a, b = calm_pair.views
    points = a.points.copy()
    if damage == "nan":
        points[0, 0] = np.nan
    elif damage == "inf":
        points[-1, 2] = np.inf
    else:
        points = points[:0]
    header = a.header.model_copy(update={"n_points": len(points)})
    with pytest.raises(CorruptScan):
        service.handle_scan(header, points)
    assert service.counters["rejected_scans"] == 1
    assert service.handle_scan(b.header, b.points) == []  # the refused scan never waits for a partner
    assert service.handle_scan(a.header, a.points)  # the service goes on


def test_scans_of_other_usvs_and_far_apart_times(service: FusionService, calm_pair: SimPair) -> None:
    a, b = calm_pair.views
    other = a.header.model_copy(update={"asset": "usv_z"})
    assert service.handle_scan(other, a.points) == [] and service.counters["other_usv_scans"] == 1
    late = b.header.model_copy(update={"capture_time": b.header.capture_time + timedelta(seconds=1)})
    assert service.handle_scan(a.header, a.points) == []
    assert service.handle_scan(late, b.points) == []
    assert service.counters["pairs"] == 0
