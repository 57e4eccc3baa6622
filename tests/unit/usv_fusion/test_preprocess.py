"""Input checks, own-hull removal and sea-surface removal."""

from __future__ import annotations

import numpy as np
import pytest

from evaluation.usv_fusion.simdata import SimPair
from services.usv_fusion.config import PipelineConfig
from services.usv_fusion.frames import place
from services.usv_fusion.preprocess import CorruptScan, check_points, hull_mask, preprocess


@pytest.mark.parametrize(
    ("points", "reason"),
    [
        (np.zeros((0, 4), np.float32), "no points"),
        (np.array([[1.0, np.nan, 0.0, 0.5]], np.float32), "NaN or infinite"),
        (np.array([[1.0, 2.0, np.inf]], np.float32), "NaN or infinite"),
        (np.zeros((5, 2), np.float32), "must be"),
    ],
)
def test_corrupt_points_are_refused(points: np.ndarray, reason: str) -> None:
    with pytest.raises(CorruptScan, match=reason):
        check_points(points)


def test_xyz_scans_get_zero_intensity() -> None:
    out = check_points(np.ones((3, 3), np.float32))
    assert out.shape == (3, 4) and np.all(out[:, 3] == 0)


def _kept_labels(sim: SimPair, k: int, config: PipelineConfig) -> tuple[np.ndarray, float]:
    view = sim.views[k]
    filtered = preprocess(
        check_points(view.points),
        place(view.header.pose, view.header.sensor_height_m, sim.frame),
        config.hull,
        config.sea,
    )
    return sim.labels[k][filtered.index], filtered.water_threshold_m


def test_own_hull_box_holds_the_own_deck_and_nothing_else(calm_pair: SimPair) -> None:
    config = PipelineConfig()
    for k in range(2):
        labels = calm_pair.labels[k]
        inside = hull_mask(calm_pair.views[k].points[:, :3], config.hull)
        own = labels == calm_pair.usv_ids[k]
        assert own.sum() > 20  # the HDL-32E sees its own deck
        assert inside[own].mean() > 0.99
        assert not np.any(inside & (labels >= 10))


@pytest.mark.parametrize(("fixture", "water_left"), [("calm_pair", 0.02), ("choppy_pair", 0.25)])
def test_sea_surface_is_removed_and_obstacles_kept(
    fixture: str, water_left: float, request: pytest.FixtureRequest
) -> None:
    """Most water returns go; in rough seas some clutter is left for the network's clutter class."""
    sim: SimPair = request.getfixturevalue(fixture)
    config = PipelineConfig()
    for k in range(2):
        kept, threshold = _kept_labels(sim, k, config)
        water_in = int((sim.labels[k] == 0).sum())
        assert water_in > 100
        assert (kept == 0).sum() <= water_left * water_in
        assert not np.any(kept == sim.usv_ids[k])
        obstacles_in = int((sim.labels[k] >= 10).sum())
        assert (kept >= 10).sum() >= 0.6 * obstacles_in
    assert threshold > 0


def test_rougher_sea_raises_the_threshold(calm_pair: SimPair, choppy_pair: SimPair) -> None:
    config = PipelineConfig()
    assert _kept_labels(choppy_pair, 0, config)[1] > _kept_labels(calm_pair, 0, config)[1] + 0.1
