"""3D boxes of actors and buildings, placed on the ground, taken into a camera frame and clipped to its view."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from services.sim.world.scene import World, WorldState
from shared.geometry.camera import Intrinsics
from shared.geometry.projection import CameraPose, world_to_camera

logger = logging.getLogger(__name__)

UNIT_CORNERS = np.array(
    [[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0], [1, 1, 1], [-1, 1, 1], [-1, -1, 1], [1, -1, 1]], dtype=np.float64
)
"""Box corners in units of (half length, half width, height): bottom 0-3, top 4-7."""
FACES = np.array([[0, 1, 2, 3], [4, 5, 6, 7], [0, 3, 7, 4], [1, 5, 6, 2], [0, 4, 5, 1], [3, 2, 6, 7]])
"""Corner indices of the six faces: bottom, top, front (+x), back (-x), left (+y), right (-y)."""
NEAR_M = 0.05
VIEW_MARGIN = 1.25
"""Faces are clipped to a frustum this much wider than the image before projection."""


@dataclass(frozen=True)
class Boxes:
    """Boxes in the map frame: corners (B, 8, 3) as map x, y and ellipsoidal height."""

    corners: np.ndarray
    owner: np.ndarray
    """(B,) index of the object each box belongs to."""
    bgr: np.ndarray
    """(B, 3) colour."""
    temp_c: np.ndarray
    """(B,) surface temperature (deg C)."""


def place_points(centre_xy: np.ndarray, yaw: np.ndarray, ground_h: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Body-frame points (B, K, 3) of objects at map centres (B, 2), yaws (B,), ground heights (B,) to map (x, y, h)."""
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    x = centre_xy[:, 0:1] + c * local[..., 0] - s * local[..., 1]
    y = centre_xy[:, 1:2] + s * local[..., 0] + c * local[..., 1]
    return np.stack([x, y, ground_h[:, None] + local[..., 2]], axis=-1)


def actor_boxes(world: World, state: WorldState, night: bool, owner_offset: int = 0) -> Boxes:
    """Every part of every actor as a box."""
    local, centre, yaw, ground, owner, bgr, temp = [], [], [], [], [], [], []
    for i, st in enumerate(state.actors):
        body = world.body(st.id)
        for p in body.parts:
            half = np.array([p.length / 2, p.width / 2, p.height])
            local.append(UNIT_CORNERS * half + [p.x, p.y, p.z])
            centre.append((st.x, st.y))
            yaw.append(st.yaw_map_rad)
            ground.append(st.h)
            owner.append(owner_offset + i)
            bgr.append(p.bgr)
            temp.append(p.temperature(night, st.active))
    if not local:
        return _empty()
    corners = place_points(np.array(centre), np.array(yaw), np.array(ground), np.array(local))
    return Boxes(corners, np.array(owner), np.array(bgr, float), np.array(temp))


def building_boxes(world: World, night: bool, owner_offset: int) -> Boxes:
    """Buildings as boxes sunk 1 m into the ground (no gap on slopes), owned by ``owner_offset`` + index."""
    bs = world.layout.buildings
    if not bs:
        return _empty()
    lat, lon = world.frame.to_geodetic([b.x for b in bs], [b.y for b in bs])
    ground = world.ground_height(lat, lon)
    local = np.array([UNIT_CORNERS * [b.length / 2, b.width / 2, b.height + 1.0] - [0, 0, 1.0] for b in bs])
    corners = place_points(np.array([[b.x, b.y] for b in bs]), np.array([b.yaw_rad for b in bs]), ground, local)
    temp = np.full(len(bs), 11.0 if night else 22.0)
    return Boxes(
        corners,
        owner_offset + np.arange(len(bs)),
        np.array([b.wall_bgr for b in bs], float),
        temp,
    )


def _empty() -> Boxes:
    return Boxes(np.zeros((0, 8, 3)), np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0))


def concat(a: Boxes, b: Boxes) -> Boxes:
    """Both box sets as one."""
    return Boxes(
        np.concatenate([a.corners, b.corners]),
        np.concatenate([a.owner, b.owner]),
        np.concatenate([a.bgr, b.bgr]),
        np.concatenate([a.temp_c, b.temp_c]),
    )


def map_to_camera(world: World, pose: CameraPose, xyh: np.ndarray) -> np.ndarray:
    """Map points (..., 3) as (x, y, h) to camera-frame coordinates (..., 3)."""
    flat = xyh.reshape(-1, 3)
    lat, lon = world.frame.to_geodetic(flat[:, 0], flat[:, 1])
    return world_to_camera(pose, lat, lon, flat[:, 2]).reshape(xyh.shape)


@dataclass(frozen=True)
class Face:
    """A visible face clipped to the view: camera-frame polygon, depth, shading normal and its box."""

    box: int
    face: int
    polygon: np.ndarray
    """(M, 3) camera-frame vertices, M >= 3."""
    depth: float
    normal: np.ndarray


def _clip(poly: np.ndarray, planes: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman clipping of a convex polygon (M, 3) by half-spaces n . p >= offset."""
    out = poly
    for n, off in zip(planes, offsets, strict=True):
        if len(out) == 0:
            break
        d = out @ n - off
        nxt = np.roll(out, -1, axis=0)
        dn = np.roll(d, -1)
        pts = []
        for p, q, dp, dq in zip(out, nxt, d, dn, strict=True):
            if dp >= 0:
                pts.append(p)
            if (dp >= 0) != (dq >= 0):
                pts.append(p + (q - p) * (dp / (dp - dq)))
        out = np.array(pts) if pts else np.zeros((0, 3))
    return out


def frustum_planes(intrinsics: Intrinsics) -> np.ndarray:
    """Inward normals of a frustum a little wider than the image (camera frame), plus the near plane."""
    kx = VIEW_MARGIN * max(intrinsics.cx + 0.5, intrinsics.width - 0.5 - intrinsics.cx) / intrinsics.fx
    ky = VIEW_MARGIN * max(intrinsics.cy + 0.5, intrinsics.height - 0.5 - intrinsics.cy) / intrinsics.fy
    return np.array([[0, 0, 1.0], [-1, 0, kx], [1, 0, kx], [0, -1, ky], [0, 1, ky]])


def visible_faces(cam: np.ndarray, planes: np.ndarray) -> list[Face]:
    """Front-facing faces of boxes (B, 8, 3 in camera frame), clipped to the frustum, far to near."""
    if len(cam) == 0:
        return []
    quads = cam[:, FACES]  # (B, 6, 4, 3)
    centre = cam.mean(axis=1)  # (B, 3)
    fc = quads.mean(axis=2)  # (B, 6, 3)
    normal = np.cross(quads[:, :, 1] - quads[:, :, 0], quads[:, :, 3] - quads[:, :, 0])
    outward = np.einsum("bfi,bfi->bf", normal, fc - centre[:, None, :])
    normal = np.where(outward[..., None] < 0, -normal, normal)
    facing = np.einsum("bfi,bfi->bf", normal, fc) < 0
    offsets = np.array([NEAR_M, 0.0, 0.0, 0.0, 0.0])
    inside = np.einsum("bfvi,pi->bfvp", quads, planes) >= offsets  # (B, 6, 4, P)
    all_in = inside.all(axis=(2, 3))
    outside_one = (~inside).all(axis=2).any(axis=2)
    faces: list[Face] = []
    for b, f in zip(*np.nonzero(facing & ~outside_one), strict=True):
        poly = quads[b, f] if all_in[b, f] else _clip(quads[b, f], planes, offsets)
        if len(poly) < 3:
            continue
        n = normal[b, f]
        faces.append(Face(int(b), int(f), poly, float(np.linalg.norm(fc[b, f])), n / (np.linalg.norm(n) or 1.0)))
    faces.sort(key=lambda fa: -fa.depth)
    return faces
