"""Stable CoT uids for USV obstacles: each report names its obstacles anew, so nearby ones keep their uid."""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime

import numpy as np

from shared.contracts.usv import Obstacle

EARTH_RADIUS_M = 6_371_008.8


@dataclass
class _Known:
    number: int
    lat: float
    lon: float
    seen: datetime


class ObstacleIds:
    """Per group, matches each report's obstacles to the previous ones (nearest first, within a gate)."""

    def __init__(self, gate_m: float, forget_s: float) -> None:
        self.gate_m = gate_m
        self.forget_s = forget_s
        self._known: dict[str, list[_Known]] = {}
        self._next: dict[str, int] = {}

    def assign(self, group: str, capture_time: datetime, obstacles: list[Obstacle]) -> list[int]:
        """A number per obstacle, in order: the matched previous obstacle's, else a new one."""
        known = [k for k in self._known.get(group, []) if abs((capture_time - k.seen).total_seconds()) <= self.forget_s]
        numbers: list[int | None] = [None] * len(obstacles)
        taken: set[int] = set()
        if known and obstacles:
            distance = _distances(obstacles, known)
            rows, cols = np.nonzero(distance <= self.gate_m)
            for flat in np.argsort(distance[rows, cols], kind="stable"):
                i, j = int(rows[flat]), int(cols[flat])
                if numbers[i] is None and j not in taken:
                    numbers[i] = known[j].number
                    taken.add(j)
        kept = {k.number: k for k in known}
        out: list[int] = []
        for obstacle, matched in zip(obstacles, numbers, strict=True):
            number = self._next.get(group, 0) if matched is None else matched
            if matched is None:
                self._next[group] = number + 1
            kept[number] = _Known(number, obstacle.position.lat, obstacle.position.lon, capture_time)
            out.append(number)
        self._known[group] = list(kept.values())
        return out


def _distances(obstacles: list[Obstacle], known: list[_Known]) -> np.ndarray:
    """(len(obstacles), len(known)) horizontal distances (m), equirectangular (obstacles are metres apart)."""
    lat = np.radians([o.position.lat for o in obstacles])[:, None]
    lon = np.radians([o.position.lon for o in obstacles])[:, None]
    klat = np.radians([k.lat for k in known])[None, :]
    klon = np.radians([k.lon for k in known])[None, :]
    dlon = (lon - klon + math.pi) % (2 * math.pi) - math.pi
    x = dlon * np.cos((lat + klat) / 2)
    return np.asarray(EARTH_RADIUS_M * np.hypot(x, lat - klat))
