"""Image imperfections on demand: sensor noise, motion blur, and the thermal camera's response."""

from __future__ import annotations

import logging
import math

import cv2
import numpy as np

logger = logging.getLogger(__name__)

NOISE_PAD = 48


class NoiseBank:
    """A seeded field of Gaussian noise larger than the image; each frame adds a seeded crop of it."""

    def __init__(self, height: int, width: int, channels: int, seed: int) -> None:
        rng = np.random.default_rng([seed, 31])
        shape = (height + NOISE_PAD, width + NOISE_PAD) + ((channels,) if channels > 1 else ())
        self.field = rng.standard_normal(shape, dtype=np.float32)
        self.height, self.width = height, width
        self._scaled: dict[float, np.ndarray] = {}

    def add(self, image: np.ndarray, sigma: float, frame_seed: int) -> np.ndarray:
        """``image`` (uint8) plus noise of standard deviation ``sigma`` (digital numbers)."""
        if sigma <= 0:
            return image
        key = round(sigma, 2)
        field = self._scaled.get(key)
        if field is None:
            field = self._scaled[key] = np.round(self.field * key).astype(np.int16)
        rng = np.random.default_rng([frame_seed, 32])
        dy, dx = (int(v) for v in rng.integers(0, NOISE_PAD, 2))
        crop = field[dy : dy + self.height, dx : dx + self.width]
        return cv2.add(image, crop, dtype=cv2.CV_8U)


def motion_blur(image: np.ndarray, dx: float, dy: float) -> np.ndarray:
    """Blur along the image motion (dx, dy) in pixels during the exposure (no-op below a pixel)."""
    length = math.hypot(dx, dy)
    if length < 1.0:
        return image
    n = math.ceil(length) | 1
    kernel = np.zeros((n, n), dtype=np.float32)
    c = n // 2
    ux, uy = dx / length, dy / length
    for s in np.linspace(-length / 2, length / 2, 2 * n):
        kernel[round(c + s * uy), round(c + s * ux)] += 1.0
    kernel /= kernel.sum()
    return cv2.filter2D(image, -1, kernel, borderType=cv2.BORDER_REFLECT)


def vignetting_gain(height: int, width: int, strength: float) -> np.ndarray:
    """float32 gain 1 at the centre falling to (1 - strength) in the corners, quadratic in radius."""
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
    r2 = ((xx - (width - 1) / 2) ** 2 + (yy - (height - 1) / 2) ** 2) / (
        ((width - 1) / 2) ** 2 + ((height - 1) / 2) ** 2
    )
    return (1.0 - strength * r2).astype(np.float32)


class ThermalResponse:
    """Temperature (deg C, float32) to 8-bit counts like an uncooled microbolometer with AGC.

    Optics blur, a percentile automatic gain, vignetting, a fixed column pattern and temporal noise.
    """

    def __init__(self, height: int, width: int, seed: int) -> None:
        rng = np.random.default_rng([seed, 41])
        self.vignette = vignetting_gain(height, width, 0.22)
        self.columns = np.tile(rng.normal(0.0, 1.3, width).astype(np.float32), (height, 1))
        self.noise = NoiseBank(height, width, 1, seed)

    def counts(
        self, temp_c: np.ndarray, frame_seed: int, noise: bool = True, sky: np.ndarray | None = None
    ) -> np.ndarray:
        """uint8 frame of a temperature image; the gain is set on the ground (not on ``sky`` pixels)."""
        t = cv2.GaussianBlur(temp_c, (0, 0), 0.8)
        sample = t[::4, ::4] if sky is None else t[::4, ::4][~sky[::4, ::4]]
        if sample.size == 0:
            sample = t[::4, ::4]
        lo = float(np.percentile(sample, 0.5))
        hi = max(float(np.percentile(sample, 99.0)), lo + 10.0)
        gain = 235.0 / (hi - lo)
        counts = (t - lo) * gain + 10.0
        counts *= self.vignette
        if noise:
            counts += self.columns
        out = np.clip(counts, 0.0, 255.0).astype(np.uint8)
        return self.noise.add(out, 1.4, frame_seed) if noise else out
