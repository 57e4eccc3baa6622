"""Per-frame ground truth of every object in view: true pixel, box, truncation, occlusion, WGS84 position.

Pixel coordinates follow ``shared.geometry`` (OpenCV: integers at pixel centres) for ``pixel``; boxes are in
image-edge coordinates (the image spans [0, width] x [0, height]; pixel i covers [i, i + 1]), as COCO,
VisDrone and YOLO count them: edge = centre + 0.5.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import cv2
import numpy as np

from services.sim.world.actors import ActorKind, Category
from services.sim.world.rig import CameraView
from services.sim.world.scene import World, WorldState
from services.sim.world.shapes import map_to_camera, place_points
from shared.geometry.projection import world_to_pixel

if TYPE_CHECKING:
    from services.sim.world.shapes import Boxes, Face

logger = logging.getLogger(__name__)

SHIFT = 4
FOOTPRINT_SAMPLES = 96
"""Points along a footprint outline: dense enough that lens distortion cannot bend an edge past the box."""


@dataclass(frozen=True)
class ObjectTruth:
    """What is true about one object in one frame."""

    actor_id: int
    kind: ActorKind
    category: Category
    lat: float
    lon: float
    h: float
    """Ellipsoidal height of the ground contact point (m)."""
    ve: float
    vn: float
    speed: float
    heading_deg: float
    pixel: tuple[float, float]
    """Distorted pixel (u, v) of the ground contact point (centre convention); may lie off the image."""
    pixel_in_image: bool
    bbox: tuple[float, float, float, float]
    """(x1, y1, x2, y2) in image-edge coordinates, clipped to the image; contains footprint and body."""
    truncation: float
    """Share of the unclipped box area outside the image."""
    occlusion: float
    """Share of the object's own silhouette hidden by nearer objects."""
    visible_px: int
    range_m: float
    """Slant distance from the camera to the ground contact point (m)."""

    @property
    def visible(self) -> bool:
        """At least one pixel of the object is seen."""
        return self.visible_px > 0


def footprints_camera(world: World, view: CameraView, state: WorldState, indices: list[int]) -> np.ndarray:
    """Footprint outlines (K, N, 3) of the actors at ``indices`` in camera coordinates."""
    outlines = []
    for i in indices:
        body = world.body(state.actors[i].id)
        fp = body.footprint(FOOTPRINT_SAMPLES)
        if len(fp) < FOOTPRINT_SAMPLES:
            fp = _densify(fp, FOOTPRINT_SAMPLES // len(fp))
        outlines.append(np.column_stack([fp, np.zeros(len(fp))]))
    n = max(len(o) for o in outlines)
    local = np.array([np.vstack([o, np.repeat(o[-1:], n - len(o), axis=0)]) for o in outlines])
    st = [state.actors[i] for i in indices]
    pts = place_points(
        np.array([[s.x, s.y] for s in st]), np.array([s.yaw_map_rad for s in st]), np.array([s.h for s in st]), local
    )
    return map_to_camera(world, view.pose, pts)


def _densify(poly: np.ndarray, per_edge: int) -> np.ndarray:
    nxt = np.roll(poly, -1, axis=0)
    t = np.arange(per_edge) / per_edge
    return (poly[:, None, :] * (1 - t)[None, :, None] + nxt[:, None, :] * t[None, :, None]).reshape(-1, 2)


def object_truths(
    world: World,
    view: CameraView,
    state: WorldState,
    faces: list[Face],
    projected: list[np.ndarray | None],
    boxes: Boxes,
    ids: np.ndarray,
) -> list[ObjectTruth]:
    """Truth for every actor with a face in the view (visible or hidden behind others)."""
    n_actors = len(state.actors)
    per_actor: dict[int, list[np.ndarray]] = {}
    for face, px in zip(faces, projected, strict=True):
        owner = int(boxes.owner[face.box])
        if px is not None and owner < n_actors:
            per_actor.setdefault(owner, []).append(px)
    if not per_actor:
        return []
    indices = sorted(per_actor)
    k = view.intrinsics
    h, w = ids.shape
    counts = np.bincount(ids.ravel(), minlength=n_actors + 1)
    foot_cam = footprints_camera(world, view, state, indices)
    st = [state.actors[i] for i in indices]
    ground_px, _ = world_to_pixel(view.pose, k, [s.lat for s in st], [s.lon for s in st], [s.h for s in st])
    ground_cam = map_to_camera(world, view.pose, np.array([[s.x, s.y, s.h] for s in st]))
    n_foot = foot_cam.shape[1]
    foot_px = k.project_camera(foot_cam.reshape(-1, 3)).reshape(len(indices), n_foot, 2)
    foot_ok = np.isfinite(foot_px).all(axis=2) & (foot_cam[..., 2] > 0.05)
    out = []
    for j, i in enumerate(indices):
        polys = per_actor[i]
        fpx = foot_px[j][foot_ok[j]]
        allp = np.vstack([*polys, fpx])
        x1, y1 = allp.min(axis=0) + 0.5
        x2, y2 = allp.max(axis=0) + 0.5
        full_area = max((x2 - x1) * (y2 - y1), 1e-9)
        cx1, cy1, cx2, cy2 = max(0.0, x1), max(0.0, y1), min(float(w), x2), min(float(h), y2)
        if cx2 <= cx1 or cy2 <= cy1:
            continue
        trunc = 1.0 - (cx2 - cx1) * (cy2 - cy1) / full_area
        silhouette = _silhouette_px(polys, (cx1, cy1, cx2, cy2))
        visible = int(counts[i + 1])
        occl = float(np.clip(1.0 - visible / silhouette, 0.0, 1.0)) if silhouette else 1.0
        s = st[j]
        gp = ground_px[j]
        in_img = bool(np.isfinite(gp).all() and k.in_image(gp[None, :])[0])
        out.append(
            ObjectTruth(
                actor_id=s.id,
                kind=s.kind,
                category=s.category,
                lat=s.lat,
                lon=s.lon,
                h=s.h,
                ve=s.ve,
                vn=s.vn,
                speed=s.speed,
                heading_deg=s.heading_deg,
                pixel=(float(gp[0]), float(gp[1])),
                pixel_in_image=in_img,
                bbox=(cx1, cy1, cx2, cy2),
                truncation=float(np.clip(trunc, 0.0, 1.0)),
                occlusion=occl,
                visible_px=visible,
                range_m=float(np.linalg.norm(ground_cam[j])),
            )
        )
    return out


def _silhouette_px(polys: list[np.ndarray], box: tuple[float, float, float, float]) -> int:
    """Pixels the object's faces cover inside the (clipped) box when drawn alone."""
    x0, y0 = math.floor(box[0]), math.floor(box[1])
    x1, y1 = math.ceil(box[2]), math.ceil(box[3])
    roi = np.zeros((max(1, y1 - y0), max(1, x1 - x0)), dtype=np.uint8)
    for px in polys:
        pts = np.round((px - [x0, y0]) * (1 << SHIFT)).astype(np.int32)
        cv2.fillConvexPoly(roi, pts, 1, cv2.LINE_8, SHIFT)
    return int(np.count_nonzero(roi))
