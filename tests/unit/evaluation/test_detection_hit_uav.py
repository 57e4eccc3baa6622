"""Optional checks on the real HIT-UAV val split, when it lies beside the repository (marked slow)."""

from __future__ import annotations

from pathlib import Path

import pytest

from evaluation.detection.datasets import load_dataset
from evaluation.detection.evaluate import evaluate
from services.detection.registry import MODELS_DIR

HIT_UAV = Path(__file__).resolve().parents[4] / "shared" / "datasets" / "hit-uav"

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not (HIT_UAV / "val.txt").is_file(), reason="HIT-UAV is not at ../shared/datasets/hit-uav"),
]


def test_val_split_reads_with_dontcare_as_ignore() -> None:
    samples = load_dataset(HIT_UAV / "images", HIT_UAV / "annotations", "voc", split=HIT_UAV / "val.txt")
    assert len(samples) == 290
    labels = {b.label for s in samples for b in s.objects}
    assert labels == {"person", "vehicle"}
    assert all(b.source != "DontCare" for s in samples for b in s.objects)


@pytest.mark.skipif(not (MODELS_DIR / "thermal_detector.onnx").is_file(), reason="no models/thermal_detector.onnx")
def test_thermal_model_on_the_first_val_frames(tmp_path: Path) -> None:
    split = tmp_path / "first.txt"
    split.write_text("\n".join((HIT_UAV / "val.txt").read_text().split()[:40]))
    result = evaluate(HIT_UAV / "images", HIT_UAV / "annotations", "voc", split=split, progress=False)
    assert result["detector"] == "thermal"
    assert result["Q"] is not None and result["Q"] > 0.5
