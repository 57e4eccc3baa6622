"""When a streaming simulated camera renders: ahead of each frame's capture time by what rendering takes.

A real camera's frame leaves it a few milliseconds after its exposure; drawing the simulated world takes
tens to hundreds of milliseconds of CPU. The simulated world at a time is known in advance (actors follow
their paths, the platform its flight plan), so the camera draws the frame of world time ``t`` that long
before ``t`` and sends it at ``t``: the latency the platform is measured on is its own, not the renderer's.
A command (zoom, point) reaches the frames drawn after it, at most one frame period later than a real
camera's. Ahead by at most one frame period, so frames still go out in order and one at a time.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

SMOOTHING = 0.2
"""Weight of the newest render time in the running estimate."""
MARGIN = 1.25
"""Start this many times the estimated render time ahead (rendering time varies from frame to frame)."""


@dataclass(frozen=True, slots=True)
class RenderedFrame:
    """A frame drawn for world time ``t`` and its KLV packet, waiting to be sent at ``t``."""

    t: float
    image: np.ndarray
    klv: bytes | None


class RenderLead:
    """How far ahead of its capture time each camera starts drawing a frame (s)."""

    def __init__(self, fps: Mapping[str, float]) -> None:
        self._period = {name: 1.0 / rate for name, rate in fps.items()}
        self._estimate = dict.fromkeys(fps, 0.0)

    def of(self, camera: str) -> float:
        """The lead now: the estimated render time with a margin, at most one frame period."""
        return min(self._period[camera], MARGIN * self._estimate[camera])

    def took(self, camera: str, seconds: float) -> None:
        """Add one measured render time to the estimate."""
        old = self._estimate[camera]
        self._estimate[camera] = seconds if old == 0.0 else (1 - SMOOTHING) * old + SMOOTHING * seconds
