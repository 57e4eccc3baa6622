"""Floating bodies (buoys, boats, vessels, USVs): mesh, path, and pose on the waves at any instant."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from services.sim.harbour.labels import ObjectKind
from services.sim.harbour.meshes import Mesh
from services.sim.harbour.waves import WaveField

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Path:
    """Constant speed on a circle (``turn_rate`` != 0) or a straight line; ``speed`` 0 is at rest."""

    start_xy: tuple[float, float]
    yaw0: float
    speed: float
    turn_rate: float = 0.0

    def state(self, t: float) -> tuple[NDArray[np.float64], float, NDArray[np.float64]]:
        """Position (2,), yaw (rad, ENU, counter-clockwise from east) and velocity (2,) at time ``t``."""
        x0, y0 = self.start_xy
        yaw = self.yaw0 + self.turn_rate * t
        if abs(self.turn_rate) < 1e-12:
            dist = self.speed * t
            pos = np.array([x0 + dist * math.cos(self.yaw0), y0 + dist * math.sin(self.yaw0)])
        else:
            radius = self.speed / self.turn_rate
            pos = np.array(
                [
                    x0 + radius * (math.sin(yaw) - math.sin(self.yaw0)),
                    y0 - radius * (math.cos(yaw) - math.cos(self.yaw0)),
                ]
            )
        vel = self.speed * np.array([math.cos(yaw), math.sin(yaw)])
        return pos, yaw, vel


@dataclass(frozen=True)
class Body:
    """An object floating on the sea: its label, kind, mesh in the body frame and path.

    The body frame has x forward, y to port, z up and its origin at the waterline amidships. The last
    ``head_triangles`` triangles of the mesh are a LiDAR head, left out of its own USV's scan.
    """

    object_id: int
    kind: ObjectKind
    shape: str
    mesh: Mesh
    length: float
    beam: float
    reflectivity: float
    path: Path
    head_triangles: int = 0


@dataclass(frozen=True)
class BodyState:
    """A body's true state at one instant."""

    matrix: NDArray[np.float64]
    yaw: float
    pitch: float
    roll: float
    velocity: NDArray[np.float64]


def rotation(yaw: float, pitch: float, roll: float) -> NDArray[np.float64]:
    """Body (x forward, y port, z up) to ENU: Rz(yaw) Ry(-pitch) Rx(roll); pitch bow up, roll starboard down."""
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, sp = math.cos(-pitch), math.sin(-pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


_ALONG = np.array([-1.0, -1.0, -1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
_ACROSS = np.array([-1.0, 0.0, 1.0, -1.0, 0.0, 1.0, -1.0, 0.0, 1.0])


def body_state(body: Body, waves: WaveField, t: float) -> BodyState:
    """Pose of ``body`` at ``t``: its path in the plane, heave, pitch and roll from the wave surface under it.

    A plane is fitted (least squares) to the surface at 3 x 3 points over the waterplane (bow to stern,
    port to starboard), which averages out waves shorter than the hull; the response also falls off for
    hulls much longer than the dominant wavelength (factor 1 / (1 + (L / lambda)^2)).
    """
    xy, yaw, vel_xy = body.path.state(t)
    fwd = np.array([math.cos(yaw), math.sin(yaw)])
    port = np.array([-fwd[1], fwd[0]])
    along = _ALONG * (body.length / 2)
    across = _ACROSS * (body.beam / 2)
    samples = xy + along[:, None] * fwd + across[:, None] * port
    h = waves.height(samples, t)
    response = 1.0 / (1.0 + (body.length / max(waves.peak_wavelength_m, 1e-6)) ** 2)
    heave = response * float(h.mean())
    pitch = response * math.atan(float(along @ h / (along @ along)))
    roll = response * math.atan(float(across @ h / (across @ across)))
    matrix = np.eye(4)
    matrix[:3, :3] = rotation(yaw, pitch, roll)
    matrix[:3, 3] = [xy[0], xy[1], heave]
    dt = 0.05
    heave_rate = response * float(
        (waves.height(samples, t + dt).mean() - waves.height(samples, t - dt).mean()) / (2 * dt)
    )
    return BodyState(matrix=matrix, yaw=yaw, pitch=pitch, roll=roll, velocity=np.array([*vel_xy, heave_rate]))
