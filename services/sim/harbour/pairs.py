"""Scene generator for training and evaluating the fusion network: one seeded scan pair per call."""

from __future__ import annotations

import logging

import numpy as np

from services.sim.harbour.config import (
    HarbourConfig,
    LidarConfig,
    LidarModel,
    ObstacleMix,
    SeaConfig,
    SeaState,
    UsvConfig,
)
from services.sim.harbour.records import ScanPair
from services.sim.harbour.world import HarbourWorld

logger = logging.getLogger(__name__)

_MIX_KEY = 3


def generate_pair(
    seed: int,
    sea_state: SeaState | str = SeaState.CALM,
    n_obstacles: int = 12,
    *,
    lidar: LidarModel | str = LidarModel.HDL32,
    kind_weights: tuple[float, float, float] = (0.4, 0.4, 0.2),
    config: HarbourConfig | None = None,
    t_s: float = 0.0,
) -> ScanPair:
    """A new harbour drawn from ``seed`` and both USVs' scans of it, with poses and ground truth.

    ``n_obstacles`` is split at random (seeded) into buoys, small boats and vessels by ``kind_weights``;
    ``lidar`` sets both USVs' beam layout (``custom`` keeps the layouts of ``config``); the scene, the
    USVs, the mounting and the noise otherwise come from ``config``. Scenes are drawn at ``t_s`` = 0
    (where the USV separation and the obstacle spacing hold); the waves' phases are seeded too.
    """
    if n_obstacles < 0:
        raise ValueError("n_obstacles must be >= 0")
    weights = np.asarray(kind_weights, dtype=np.float64)
    if weights.shape != (3,) or np.any(weights < 0) or weights.sum() <= 0:
        raise ValueError("kind_weights needs three non-negative weights (buoys, small boats, vessels)")
    base = config if config is not None else HarbourConfig()
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, _MIX_KEY])))
    buoys, small, vessels = (int(v) for v in rng.multinomial(n_obstacles, weights / weights.sum()))
    mix = ObstacleMix(**{**base.scene.obstacles.model_dump(), "buoys": buoys, "small_boats": small, "vessels": vessels})
    model = LidarModel(lidar)
    usvs = base.usvs
    if model != LidarModel.CUSTOM:
        usvs = (_with_lidar_model(usvs[0], model), _with_lidar_model(usvs[1], model))
    config = HarbourConfig(
        scene=base.scene.model_copy(update={"obstacles": mix}),
        sea=SeaConfig(**{**base.sea.model_dump(), "state": SeaState(sea_state)}),
        usvs=usvs,
        pose_noise=base.pose_noise,
    )
    return HarbourWorld(config, seed).pair(t_s)


def _with_lidar_model(usv: UsvConfig, model: LidarModel) -> UsvConfig:
    lidar = LidarConfig(**{**usv.lidar.model_dump(), "model": model, "vertical_angles_deg": None})
    return UsvConfig(**{**usv.model_dump(), "lidar": lidar})
