"""The committed MGNN-DANet ONNX model: loads, matches its reference outputs, finds the partner USV."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from evaluation.usv_fusion.scoring import target_truth
from evaluation.usv_fusion.simdata import SimPair
from services.usv_fusion.config import DEFAULT_MODEL, PipelineConfig
from services.usv_fusion.features import CONTEXT, N_POINTS, PARTNER, TargetInputs
from services.usv_fusion.frames import place
from services.usv_fusion.matcher import ModelError, OnnxMatcher
from services.usv_fusion.targets import find_partner, find_targets

MODELS = sorted(DEFAULT_MODEL.parent.glob("mgnn_danet*.onnx"))


@pytest.mark.parametrize("path", MODELS, ids=[p.name for p in MODELS])
def test_onnx_output_equals_the_pytorch_reference(path: Path) -> None:
    reference = np.load(path.with_name(path.stem + ".reference.npz"))
    matcher = OnnxMatcher(path)
    out = matcher.classify(TargetInputs(reference["points"], reference["context"]))
    assert np.allclose(out.probs, reference["probs"], atol=1e-4)
    assert np.allclose(out.nodes, reference["nodes"], atol=1e-4)
    assert out.nodes.shape[1] == matcher.virtual_nodes == int(matcher.metadata["virtual_nodes"])
    assert np.allclose(out.probs.sum(axis=1), 1.0, atol=1e-5)


def test_models_for_the_ablation_exist() -> None:
    assert {OnnxMatcher(p).virtual_nodes for p in MODELS} == {0, 1, 2, 3, 4}
    assert OnnxMatcher(DEFAULT_MODEL).virtual_nodes == 2


def test_empty_batch_and_bad_inputs(matcher: OnnxMatcher) -> None:
    empty = matcher.classify(TargetInputs(np.zeros((0, N_POINTS, 4), np.float32), np.zeros((0, CONTEXT), np.float32)))
    assert empty.probs.shape == (0, 4)
    with pytest.raises(ValueError):
        matcher.classify(TargetInputs(np.zeros((2, 7, 4), np.float32), np.zeros((2, CONTEXT), np.float32)))


def test_missing_model_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="not found"):
        OnnxMatcher(tmp_path / "none.onnx")
    (tmp_path / "bad.onnx").write_bytes(b"not a model")
    with pytest.raises(ModelError, match="cannot load"):
        OnnxMatcher(tmp_path / "bad.onnx")


def test_partner_is_found_in_both_views(calm_pair: SimPair, matcher: OnnxMatcher) -> None:
    config = PipelineConfig()
    placements = [place(v.header.pose, v.header.sensor_height_m, calm_pair.frame) for v in calm_pair.views]
    for k, view in enumerate(calm_pair.views):
        targets = find_targets(view.usv, view.points, placements[k], config, matcher)
        truth = target_truth(targets, calm_pair.labels[k], calm_pair.usv_ids[1 - k])
        assert truth.sum() == 1  # the partner is one suspected target
        assert targets.classification.probs[truth, PARTNER][0] > 0.5
        found = find_partner(targets, placements[1 - k].position, config)
        assert found.partner == int(np.flatnonzero(truth)[0])
        assert found.partner_xy is not None
