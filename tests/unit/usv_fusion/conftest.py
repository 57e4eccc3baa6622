"""Shared fixtures of the USV fusion tests: a few small seeded harbour pairs and the committed model."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from evaluation.usv_fusion.scoring import target_classes
from evaluation.usv_fusion.simdata import SimPair, simulate
from services.sim.harbour import HarbourConfig
from services.sim.harbour.config import SceneConfig
from services.usv_fusion.config import DEFAULT_MODEL, FusionMode, PipelineConfig
from services.usv_fusion.features import TargetInputs
from services.usv_fusion.frames import place
from services.usv_fusion.matcher import Classification, OnnxMatcher
from services.usv_fusion.targets import segment

CLOSE = HarbourConfig(scene=SceneConfig(usv_separation_m=(12.0, 25.0)))
TEST_SEED0 = 990_500
"""Test scenes: far from the training seeds (1000-3999) and the evaluation's (900,000+)."""


@pytest.fixture(scope="session")
def calm_pair() -> SimPair:
    """A calm harbour with 8 obstacles and the USVs 12-25 m apart."""
    return simulate(TEST_SEED0, "calm", 8, config=CLOSE)


@pytest.fixture(scope="session")
def choppy_pair() -> SimPair:
    """A choppy harbour with 8 obstacles."""
    return simulate(TEST_SEED0 + 1, "choppy", 8, config=CLOSE)


@pytest.fixture(scope="session")
def pairs() -> list[SimPair]:
    """Four varied pairs (sea states in turn, 6-12 obstacles)."""
    return [simulate(TEST_SEED0 + 10 + k, ("calm", "slight", "choppy")[k % 3], 6 + 2 * k) for k in range(4)]


@pytest.fixture(scope="session")
def matcher() -> OnnxMatcher:
    """The committed MGNN-DANet model."""
    return OnnxMatcher(DEFAULT_MODEL)


class LabelMatcher:
    """A test double of the network that answers from the simulator's labels (one queued answer per view)."""

    def __init__(self, sim: SimPair, config: PipelineConfig) -> None:
        self.answers: list[np.ndarray] = []
        used = {FusionMode.SINGLE_A: (0,), FusionMode.SINGLE_B: (1,)}.get(config.mode, (0, 1))
        for k in used:
            view = sim.views[k]
            seg = segment(view.points, place(view.header.pose, view.header.sensor_height_m, sim.frame), config)
            point_labels = sim.labels[k][seg.filtered.index]
            cls, _, _ = target_classes(seg.labels, point_labels, len(seg.sizes), sim.usv_ids[k], sim.usv_ids[1 - k])
            self.answers.append(cls)

    def classify(self, inputs: TargetInputs) -> Classification:
        """The next queued answer, as one-hot probabilities."""
        cls = self.answers.pop(0)
        assert len(cls) == len(inputs)
        probs = np.zeros((len(cls), 4), dtype=np.float32)
        probs[np.arange(len(cls)), cls] = 1.0
        return Classification(probs, np.zeros((len(cls), 0, 3), dtype=np.float32))


@pytest.fixture
def truth_matcher() -> Callable[[SimPair, PipelineConfig], LabelMatcher]:
    """Build a matcher that answers the true classes of a pair's targets (both views, in order)."""
    return LabelMatcher
