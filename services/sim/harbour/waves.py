"""Sea surface: a seeded sum of directional deep-water waves scaled to a significant wave height."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from services.sim.harbour.config import SeaConfig

logger = logging.getLogger(__name__)

GRAVITY = 9.81
_SPREAD_DEG = 30.0
_BAND = (0.7, 2.5)


@dataclass(frozen=True)
class WaveField:
    """Height h(x, y, t) = sum_i a_i cos(k_i . (x, y) - w_i t + phi_i) of the water above its mean level."""

    amplitudes: NDArray[np.float64]
    wavevectors: NDArray[np.float64]
    frequencies: NDArray[np.float64]
    phases: NDArray[np.float64]
    direction_deg: float
    peak_wavelength_m: float

    @classmethod
    def from_config(cls, sea: SeaConfig, rng: np.random.Generator) -> WaveField:
        """Draw components from a Pierson-Moskowitz-shaped spectrum; 4 sqrt(sum a^2/2) equals Hs exactly."""
        preset = sea.preset()
        n = sea.components
        w_peak = 2 * math.pi / preset.peak_period_s
        edges = np.linspace(_BAND[0] * w_peak, _BAND[1] * w_peak, n + 1)
        w = edges[:-1] + rng.uniform(0.0, 1.0, n) * np.diff(edges)
        spectrum = w**-5.0 * np.exp(-1.25 * (w_peak / w) ** 4)
        amplitudes = np.sqrt(spectrum / spectrum.sum())
        target_m0 = (preset.significant_wave_height_m / 4.0) ** 2
        amplitudes *= math.sqrt(2.0 * target_m0)
        direction = float(rng.uniform(0.0, 360.0)) if sea.direction_deg is None else sea.direction_deg
        headings = np.radians(direction + rng.normal(0.0, _SPREAD_DEG, n))
        k = w**2 / GRAVITY
        wavevectors = np.stack([k * np.sin(headings), k * np.cos(headings)], axis=1)
        return cls(
            amplitudes=amplitudes,
            wavevectors=wavevectors,
            frequencies=w,
            phases=rng.uniform(0.0, 2 * math.pi, n),
            direction_deg=direction,
            peak_wavelength_m=2 * math.pi * GRAVITY / w_peak**2,
        )

    @property
    def significant_height_m(self) -> float:
        """Hs = 4 sqrt(m0) of the drawn components."""
        return 4.0 * math.sqrt(float(np.sum(self.amplitudes**2) / 2.0))

    def height(self, xy: ArrayLike, t: float) -> NDArray[np.float64]:
        """Surface height (m above mean) at points ``xy`` (..., 2) at time ``t`` (s)."""
        pts = np.asarray(xy, dtype=np.float64)
        kx, ky = self.wavevectors[:, 0], self.wavevectors[:, 1]
        phase = pts[..., :1] * kx + pts[..., 1:2] * ky - self.frequencies * t + self.phases
        return np.einsum("...k,k->...", np.cos(phase), self.amplitudes)
