"""The quay, coastline, pier and buildings that bound the harbour, and which points lie on open water."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from services.sim.harbour.meshes import Mesh, box, merge, ribbon, wall_strip

logger = logging.getLogger(__name__)

HALF_LENGTH_M = 400.0
"""The coastline runs this far either side of its foot point."""
LAND_DEPTH_M = 60.0
WALL_BOTTOM_M = -4.0
_STEP_M = 8.0


@dataclass(frozen=True)
class Coast:
    """A quay wall along a wavy coastline in a frame (u along the coast, v inland) placed in ENU.

    ``foot`` is the ENU point at u = v = 0, ``angle`` the ENU direction of +u; +v is +u turned left, so the
    water lies at v < ``offset(u)``. The pier sticks out of the coast into the water at ``pier_u``.
    """

    foot: tuple[float, float]
    angle: float
    wiggle: tuple[tuple[float, float, float], ...]
    quay_height: float
    pier_u: float
    pier_length: float
    pier_width: float
    buildings: tuple[tuple[float, float, float, float, float], ...]

    @classmethod
    def random(cls, foot: ArrayLike, angle: float, rng: np.random.Generator) -> Coast:
        """A coast through ``foot`` facing the water in direction ``angle`` - 90 deg, with random details."""
        wiggle = tuple(
            (float(rng.uniform(1.0, 5.0)), float(rng.uniform(60.0, 250.0)), float(rng.uniform(0, 2 * math.pi)))
            for _ in range(2)
        )
        buildings = tuple(
            (
                float(rng.uniform(-150.0, 150.0)),
                float(rng.uniform(15.0, 35.0)),
                float(rng.uniform(10.0, 30.0)),
                float(rng.uniform(8.0, 16.0)),
                float(rng.uniform(5.0, 15.0)),
            )
            for _ in range(int(rng.integers(2, 6)))
        )
        xy = np.asarray(foot, dtype=np.float64)
        return cls(
            foot=(float(xy[0]), float(xy[1])),
            angle=angle,
            wiggle=wiggle,
            quay_height=float(rng.uniform(1.5, 3.0)),
            pier_u=float(rng.uniform(-120.0, 120.0)),
            pier_length=float(rng.uniform(20.0, 50.0)),
            pier_width=float(rng.uniform(4.0, 8.0)),
            buildings=buildings,
        )

    def offset(self, u: ArrayLike) -> NDArray[np.float64]:
        """Coastline position v(u) (m inland of the foot point)."""
        u_arr = np.asarray(u, dtype=np.float64)
        v = np.zeros_like(u_arr)
        for amplitude, wavelength, phase in self.wiggle:
            v += amplitude * np.sin(2 * math.pi * u_arr / wavelength + phase)
        return v

    def _axes(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        along = np.array([math.cos(self.angle), math.sin(self.angle)])
        return along, np.array([-along[1], along[0]])

    def to_coast(self, xy: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(u, v) of ENU points (..., 2)."""
        along, inland = self._axes()
        rel = np.asarray(xy, dtype=np.float64) - np.asarray(self.foot)
        return rel @ along, rel @ inland

    def water_margin(self, xy: ArrayLike) -> NDArray[np.float64]:
        """Distance (m, approximate) from ENU points (..., 2) to the nearest land or pier; negative on land."""
        u, v = self.to_coast(xy)
        to_coast = self.offset(u) - v
        pier_base = float(self.offset(self.pier_u))
        du = np.abs(u - self.pier_u) - self.pier_width / 2
        dv = (pier_base - self.pier_length) - v
        outside = np.hypot(np.maximum(du, 0.0), np.maximum(dv, 0.0))
        to_pier = np.where((du <= 0) & (dv <= 0), np.maximum(du, dv), outside)
        return np.minimum(to_coast, to_pier)

    def mesh(self) -> Mesh:
        """The land in ENU: quay wall, land surface, pier and buildings."""
        u = np.arange(-HALF_LENGTH_M, HALF_LENGTH_M + _STEP_M, _STEP_M)
        shore = np.column_stack([u, self.offset(u)])
        inland = np.column_stack([u, self.offset(u) + LAND_DEPTH_M])
        h = self.quay_height
        pier_base = float(self.offset(self.pier_u))
        parts = [
            wall_strip(shore, WALL_BOTTOM_M, h),
            ribbon(inland, shore, h),
            box(
                [self.pier_width, self.pier_length + 2.0, h - 0.3 - WALL_BOTTOM_M],
                [self.pier_u, pier_base - self.pier_length / 2 + 1.0, (h - 0.3 + WALL_BOTTOM_M) / 2],
            ),
        ]
        for bu, bv, length, depth, height in self.buildings:
            parts.append(box([length, depth, height], [bu, float(self.offset(bu)) + bv, h + height / 2]))
        local = merge(parts)
        along, inland_axis = self._axes()
        xy = local.vertices[:, :1] * along + local.vertices[:, 1:2] * inland_axis + np.asarray(self.foot)
        return Mesh(np.column_stack([xy, local.vertices[:, 2]]), local.triangles)
