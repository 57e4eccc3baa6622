"""The ground each camera's rays are intersected with, built from the configuration (height grids read once)."""

from __future__ import annotations

import logging
import threading
from pathlib import Path

from services.localization.config import EllipsoidGround, GridGround, Ground, HomeGround, LocalizationSettings
from shared.geometry.surface import EllipsoidHeight, HeightGrid, HomeAltitude, Surface

logger = logging.getLogger(__name__)


class NoGround(ValueError):
    """No ground surface is configured (or usable) for a camera."""


class Grounds:
    """Per-camera ground surfaces with their height error."""

    def __init__(self, settings: LocalizationSettings) -> None:
        self.settings = settings
        self._grids: dict[Path, HeightGrid] = {}
        self._lock = threading.Lock()

    def preload(self) -> None:
        """Read every configured height grid now, so a bad file stops the service at start."""
        for ground in [self.settings.ground, *(c.ground for c in self.settings.cameras.values())]:
            if isinstance(ground, GridGround):
                self._grid(ground.path)

    def surface(self, asset: str, camera: str) -> tuple[Surface, float]:
        """(surface, 1-sigma height error in m) of ``asset/camera``; raises :class:`NoGround`."""
        ground: Ground | None = self.settings.ground_for(asset, camera)
        if ground is None:
            raise NoGround(f"no ground surface configured for {asset}/{camera} (set INUS_LOCALIZATION_GROUND)")
        if isinstance(ground, EllipsoidGround):
            return EllipsoidHeight(ground.height_m), ground.sigma_m
        if isinstance(ground, HomeGround):
            home = self.settings.homes.get(asset)
            if home is None:
                raise NoGround(f"ground is relative to home and no home height is configured for {asset}")
            return HomeAltitude(home, ground.offset_m), ground.sigma_m
        return self._grid(ground.path), ground.sigma_m

    def _grid(self, path: Path) -> HeightGrid:
        with self._lock:
            grid = self._grids.get(path)
            if grid is None:
                try:
                    grid = HeightGrid.load_npz(path)
                except (OSError, KeyError, ValueError) as exc:
                    raise NoGround(f"height grid {path} cannot be used: {exc}") from exc
                self._grids[path] = grid
                logger.info("loaded height grid %s (%dx%d)", path, *grid.heights.shape)
            return grid
