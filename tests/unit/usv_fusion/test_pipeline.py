"""The whole pipeline on small generated pairs: each obstacle once, fusion beats one view, baselines run."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from evaluation.usv_fusion.scoring import score_detections
from evaluation.usv_fusion.simdata import SimPair
from services.usv_fusion.config import ClusterMethod, FusionMode, PipelineConfig
from services.usv_fusion.pipeline import FusionPipeline


def test_dual_view_reports_each_obstacle_once(pairs: list[SimPair], truth_matcher: Callable) -> None:
    config = PipelineConfig()
    duplicates = hits = 0
    for sim in pairs:
        result = FusionPipeline(config, truth_matcher(sim, config)).run(sim.views, sim.frame)
        counts = score_detections(result.detections, sim)
        duplicates += counts.kinds.get("duplicate", 0)
        hits += counts.hits
        assert counts.kinds.get("usv", 0) == 0  # the partners were found and left out
        both = [d for d in result.detections if len(d.seen_by) == 2]
        assert both, "some obstacles are seen by both USVs and fused into one"
    assert hits > 20
    assert duplicates <= 1


def test_fusion_misses_fewer_than_one_view(pairs: list[SimPair], truth_matcher: Callable) -> None:
    missed = {}
    for mode in (FusionMode.PARTNER, FusionMode.SINGLE_A, FusionMode.SINGLE_B):
        config = PipelineConfig(mode=mode)
        missed[mode] = sum(
            (
                c := score_detections(
                    FusionPipeline(config, truth_matcher(s, config)).run(s.views, s.frame).detections, s
                )
            ).detectable
            - c.hits
            for s in pairs
        )
    assert missed[FusionMode.PARTNER] < min(missed[FusionMode.SINGLE_A], missed[FusionMode.SINGLE_B])


@pytest.mark.parametrize("method", list(ClusterMethod))
def test_every_clustering_runs_on_a_single_view(
    method: ClusterMethod, calm_pair: SimPair, truth_matcher: Callable
) -> None:
    config = PipelineConfig(mode=FusionMode.SINGLE_A, cluster=method)
    result = FusionPipeline(config, truth_matcher(calm_pair, config)).run(calm_pair.views, calm_pair.frame)
    assert result.usvs == ("usv_a",) and result.detections
    assert all(d.seen_by == ("usv_a",) for d in result.detections)
