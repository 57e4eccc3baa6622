"""Triangle meshes of the harbour's objects, built with open3d primitives and lofted hulls, in body frames."""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from numpy.typing import ArrayLike, NDArray

logger = logging.getLogger(__name__)

_BOW_SEGMENTS = 5


@dataclass(frozen=True)
class Mesh:
    """Vertices (V, 3) float64 and triangles (F, 3) int64 with outward (counter-clockwise) winding."""

    vertices: NDArray[np.float64]
    triangles: NDArray[np.int64]

    @property
    def n_triangles(self) -> int:
        """Number of triangles."""
        return int(self.triangles.shape[0])

    def translated(self, offset: ArrayLike) -> Mesh:
        """The mesh moved by ``offset`` (3,)."""
        return Mesh(self.vertices + np.asarray(offset, dtype=np.float64), self.triangles)

    def transformed(self, matrix: NDArray[np.float64]) -> NDArray[np.float64]:
        """Vertices under the 4x4 rigid transform ``matrix``."""
        return self.vertices @ matrix[:3, :3].T + matrix[:3, 3]

    def to_open3d(self) -> o3d.t.geometry.TriangleMesh:
        """The mesh as an open3d tensor triangle mesh."""
        mesh = o3d.t.geometry.TriangleMesh()
        mesh.vertex.positions = o3d.core.Tensor.from_numpy(np.ascontiguousarray(self.vertices, dtype=np.float32))
        mesh.triangle.indices = o3d.core.Tensor.from_numpy(np.ascontiguousarray(self.triangles, dtype=np.int32))
        return mesh


def _from_legacy(mesh: o3d.geometry.TriangleMesh) -> Mesh:
    return Mesh(np.asarray(mesh.vertices, dtype=np.float64).copy(), np.asarray(mesh.triangles, dtype=np.int64).copy())


def merge(meshes: Sequence[Mesh]) -> Mesh:
    """One mesh holding all of ``meshes`` (triangle order kept)."""
    offsets = np.cumsum([0, *(m.vertices.shape[0] for m in meshes[:-1])])
    return Mesh(
        np.concatenate([m.vertices for m in meshes]),
        np.concatenate([m.triangles + off for m, off in zip(meshes, offsets, strict=True)]),
    )


def box(size: ArrayLike, center: ArrayLike) -> Mesh:
    """An axis-aligned box of ``size`` (lx, ly, lz) centred at ``center``."""
    lx, ly, lz = (float(v) for v in np.asarray(size))
    legacy = o3d.geometry.TriangleMesh.create_box(lx, ly, lz)
    return _from_legacy(legacy).translated(np.asarray(center, dtype=np.float64) - [lx / 2, ly / 2, lz / 2])


def cylinder(radius: float, z_bottom: float, z_top: float, xy: ArrayLike = (0.0, 0.0), resolution: int = 20) -> Mesh:
    """A vertical cylinder from ``z_bottom`` to ``z_top`` with its axis at ``xy``."""
    height = z_top - z_bottom
    legacy = o3d.geometry.TriangleMesh.create_cylinder(radius=radius, height=height, resolution=resolution, split=1)
    x, y = (float(v) for v in np.asarray(xy))
    return _from_legacy(legacy).translated([x, y, z_bottom + height / 2])


def sphere(radius: float, center: ArrayLike, resolution: int = 10) -> Mesh:
    """A sphere of ``radius`` centred at ``center``."""
    return _from_legacy(o3d.geometry.TriangleMesh.create_sphere(radius=radius, resolution=resolution)).translated(
        center
    )


def cone(radius: float, height: float, z_base: float, resolution: int = 20) -> Mesh:
    """A vertical cone with its base disc at ``z_base`` and its apex ``height`` above."""
    legacy = o3d.geometry.TriangleMesh.create_cone(radius=radius, height=height, resolution=resolution, split=1)
    return _from_legacy(legacy).translated([0.0, 0.0, z_base])


def hull(length: float, beam: float, freeboard: float, draft: float, bow_fraction: float = 0.3) -> Mesh:
    """A closed monohull lofted from its deck outline (z = freeboard) to a narrower keel outline (z = -draft).

    The body frame has x forward, y to port, z up and its origin at the waterline amidships.
    """
    deck = _outline(length, beam, bow_fraction)
    keel = _outline(0.92 * length, 0.5 * beam, bow_fraction) + np.array([0.02 * length, 0.0])
    n = deck.shape[0]
    top = np.column_stack([deck, np.full(n, freeboard)])
    bottom = np.column_stack([keel, np.full(n, -draft)])
    vertices = np.concatenate([top, bottom, [[deck[:, 0].mean(), 0.0, freeboard]], [[keel[:, 0].mean(), 0.0, -draft]]])
    i = np.arange(n)
    j = (i + 1) % n
    top_c, bottom_c = 2 * n, 2 * n + 1
    sides = np.concatenate([np.stack([n + i, n + j, j], 1), np.stack([n + i, j, i], 1)])
    caps = np.concatenate([np.stack([np.full(n, top_c), i, j], 1), np.stack([np.full(n, bottom_c), n + j, n + i], 1)])
    return Mesh(vertices, np.concatenate([sides, caps]).astype(np.int64))


def _outline(length: float, beam: float, bow_fraction: float) -> NDArray[np.float64]:
    """Convex waterplane outline, counter-clockwise from the starboard stern corner."""
    half_l, half_b = length / 2, beam / 2
    shoulder = half_l - bow_fraction * length
    theta = np.linspace(0.0, math.pi / 2, _BOW_SEGMENTS + 1)
    starboard_bow = np.column_stack([shoulder + (half_l - shoulder) * np.sin(theta), -half_b * np.cos(theta)])
    port_bow = starboard_bow[-2::-1] * [1.0, -1.0]
    return np.concatenate([[[-half_l, -half_b]], starboard_bow, port_bow, [[-half_l, half_b]]])


def wall_strip(polyline: NDArray[np.float64], z_bottom: float, z_top: float) -> Mesh:
    """A vertical wall along ``polyline`` (P, 2), facing the right-hand side of its direction of travel."""
    p = polyline.shape[0]
    vertices = np.concatenate(
        [np.column_stack([polyline, np.full(p, z_bottom)]), np.column_stack([polyline, np.full(p, z_top)])]
    )
    i = np.arange(p - 1)
    tris = np.concatenate([np.stack([i, i + 1, p + i + 1], 1), np.stack([i, p + i + 1, p + i], 1)])
    return Mesh(vertices, tris.astype(np.int64))


def ribbon(left: NDArray[np.float64], right: NDArray[np.float64], z: float) -> Mesh:
    """A horizontal surface at height ``z`` between two polylines of equal length (normals up)."""
    p = left.shape[0]
    vertices = np.concatenate([np.column_stack([right, np.full(p, z)]), np.column_stack([left, np.full(p, z)])])
    i = np.arange(p - 1)
    tris = np.concatenate([np.stack([i, i + 1, p + i + 1], 1), np.stack([i, p + i + 1, p + i], 1)])
    return Mesh(vertices, tris.astype(np.int64))


def disc_grid(radius: float, spacing: float) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """A square grid of ``spacing`` clipped to a disc of ``radius``: (xy offsets, triangles), normals up."""
    n = 2 * math.ceil(radius / spacing) + 1
    axis = (np.arange(n) - n // 2) * spacing
    gx, gy = np.meshgrid(axis, axis)
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    r, c = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (r * n + c).ravel()
    b, d, e = a + 1, a + n, a + n + 1
    triangles = np.concatenate([np.stack([a, b, e], 1), np.stack([a, e, d], 1)])
    inside = np.linalg.norm(xy[triangles].mean(axis=1), axis=1) <= radius + spacing
    return xy, triangles[inside].astype(np.int64)
