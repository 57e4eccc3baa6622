"""Actors: people and vehicles, their body shapes (boxes), colours and surface temperatures."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

logger = logging.getLogger(__name__)


class ActorKind(StrEnum):
    """What an actor is."""

    PERSON = "person"
    CAR = "car"
    VAN = "van"
    TRUCK = "truck"


class Category(StrEnum):
    """The two classes the platform detects."""

    PERSON = "person"
    VEHICLE = "vehicle"


CATEGORY_OF = {
    ActorKind.PERSON: Category.PERSON,
    ActorKind.CAR: Category.VEHICLE,
    ActorKind.VAN: Category.VEHICLE,
    ActorKind.TRUCK: Category.VEHICLE,
}


@dataclass(frozen=True)
class Part:
    """A box of an actor's body in its own frame: x forward, y left, z up from the ground (m)."""

    x: float
    y: float
    z: float
    """Height of the box's bottom face above the ground."""
    length: float
    width: float
    height: float
    bgr: tuple[int, int, int]
    temp_c: tuple[float, float]
    """Surface temperature (deg C) by day and by night while active (walking, engine running)."""
    idle_c: tuple[float, float] | None = None
    """Temperatures by day and night when idle (a parked vehicle); None: as when active."""

    def temperature(self, night: bool, active: bool) -> float:
        """Surface temperature (deg C) for the variant and activity."""
        temps = self.temp_c if active or self.idle_c is None else self.idle_c
        return temps[1] if night else temps[0]


@dataclass(frozen=True)
class Body:
    """An actor's shape: its footprint and the boxes drawn for it."""

    kind: ActorKind
    length: float
    width: float
    height: float
    parts: tuple[Part, ...]

    @property
    def category(self) -> Category:
        """person or vehicle."""
        return CATEGORY_OF[self.kind]

    def footprint(self, n_ellipse: int = 16) -> np.ndarray:
        """Footprint outline (N, 2) in the body frame: a rectangle (vehicles) or an ellipse (people)."""
        if self.kind is ActorKind.PERSON:
            a = np.linspace(0.0, 2 * np.pi, n_ellipse, endpoint=False)
            return np.column_stack([0.5 * self.length * np.cos(a), 0.5 * self.width * np.sin(a)])
        hl, hw = self.length / 2, self.width / 2
        return np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])


_CAR_PAINT = [
    (40, 40, 40),
    (230, 230, 230),
    (200, 200, 205),
    (40, 40, 170),
    (150, 90, 30),
    (60, 110, 60),
    (30, 30, 110),
    (120, 120, 120),
    (20, 140, 200),
    (170, 170, 160),
]
_CLOTHES = [
    (40, 40, 40),
    (140, 60, 20),
    (30, 30, 150),
    (200, 200, 200),
    (60, 120, 60),
    (120, 120, 120),
    (20, 90, 170),
    (90, 40, 100),
    (30, 160, 200),
    (180, 130, 80),
]
_SKIN = [(120, 160, 210), (90, 130, 180), (60, 90, 130), (140, 180, 225)]
_GLASS = (70, 55, 45)
_TYRE = (25, 25, 25)


def _pick(rng: np.random.Generator, palette: list[tuple[int, int, int]]) -> tuple[int, int, int]:
    c = palette[int(rng.integers(len(palette)))]
    jitter = rng.integers(-12, 13, 3)
    return tuple(int(np.clip(v + j, 0, 255)) for v, j in zip(c, jitter, strict=True))  # type: ignore[return-value]


def person_body(rng: np.random.Generator) -> Body:
    """A standing person, 1.55-1.95 m tall."""
    h = float(rng.uniform(1.55, 1.95))
    depth, width = 0.32, 0.5
    trousers, shirt, skin = _pick(rng, _CLOTHES), _pick(rng, _CLOTHES), _pick(rng, _SKIN)
    parts = (
        Part(0.0, 0.0, 0.0, 0.24, 0.34, 0.47 * h, trousers, (29.0, 27.0)),
        Part(0.0, 0.0, 0.47 * h, depth, width, 0.36 * h, shirt, (30.0, 28.5)),
        Part(0.0, 0.0, 0.85 * h, 0.2, 0.18, 0.15 * h, skin, (34.5, 34.0)),
    )
    return Body(ActorKind.PERSON, depth, width, h, parts)


def vehicle_body(rng: np.random.Generator, kind: ActorKind) -> Body:
    """A car, van or truck with plausible dimensions, paint and engine heat."""
    paint = _pick(rng, _CAR_PAINT)
    if kind is ActorKind.CAR:
        length, width, height = rng.uniform(3.9, 4.8), rng.uniform(1.7, 1.9), rng.uniform(1.38, 1.52)
        low = 0.58 * height
        parts = (
            Part(0.0, 0.0, 0.0, length, width, 0.3, _TYRE, (38.0, 30.0), (22.0, 7.0)),
            Part(-0.14 * length, 0.0, 0.3, 0.72 * length, width, low - 0.3, paint, (26.0, 13.0), (24.0, 8.0)),
            Part(0.36 * length, 0.0, 0.3, 0.28 * length, width, low - 0.3, paint, (68.0, 62.0), (24.0, 8.0)),
            Part(-0.06 * length, 0.0, low, 0.5 * length, 0.88 * width, height - low, _GLASS, (16.0, 4.0)),
        )
    elif kind is ActorKind.VAN:
        length, width, height = rng.uniform(4.8, 5.6), rng.uniform(1.9, 2.1), rng.uniform(1.9, 2.4)
        parts = (
            Part(0.0, 0.0, 0.0, length, width, 0.35, _TYRE, (38.0, 30.0), (22.0, 7.0)),
            Part(-0.1 * length, 0.0, 0.35, 0.8 * length, width, height - 0.35, paint, (26.0, 13.0), (24.0, 8.0)),
            Part(0.4 * length, 0.0, 0.35, 0.2 * length, width, 0.6 * (height - 0.35), paint, (64.0, 58.0), (24.0, 8.0)),
            Part(
                0.4 * length,
                0.0,
                0.35 + 0.6 * (height - 0.35),
                0.2 * length,
                0.92 * width,
                0.4 * (height - 0.35),
                _GLASS,
                (16.0, 4.0),
            ),
        )
    else:
        length, width, height = rng.uniform(7.0, 10.0), rng.uniform(2.4, 2.55), rng.uniform(3.0, 3.8)
        cab = 2.2
        cargo = (int(rng.integers(170, 240)),) * 3
        parts = (
            Part(0.0, 0.0, 0.0, length, width, 0.55, _TYRE, (40.0, 32.0), (22.0, 7.0)),
            Part(length / 2 - cab / 2, 0.0, 0.55, cab, width, 0.65 * height - 0.55, paint, (70.0, 64.0), (24.0, 8.0)),
            Part(length / 2 - cab / 2, 0.0, 0.65 * height, cab, 0.95 * width, 0.2 * height, _GLASS, (16.0, 4.0)),
            Part(-cab / 2 - 0.15, 0.0, 0.9, length - cab - 0.3, width, height - 0.9, cargo, (25.0, 10.0), (24.0, 8.0)),
        )
    return Body(kind, float(length), float(width), float(height), parts)
