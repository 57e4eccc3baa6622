"""Which pixel of a box stands for the object on the ground: centroid, bottom centre, or footprint centre.

Boxes are in image-edge coordinates (the image spans [0, width] x [0, height], as detectors and COCO count
them); the geometry library's pixels are centred on integers, so a box point p is the pixel p - 0.5.

The contact point. An upright object of height H and footprint depth D (along the ground direction that
goes up the image) seen from above at an angle spans, from the box's bottom edge up, its footprint
(foreshortened) and then its height. The bottom edge's ray meets the ground at the near edge of the footprint,
P_b. The far top edge of the object, P_b + D g + H up (g: the ground direction of image-up at P_b), must
project onto the box's top edge: that one condition gives D, solved along the ray geometry (no small-angle or
flat-image approximation). The anchor is the footprint centre P_b + D/2 g, projected back into the image, so
the error propagation sees it as an ordinary pixel. Looking straight down D is the whole box, and the anchor
is the centroid; looking level D is 0, and the anchor is the bottom centre. Away from the image's middle
column, verticals lean towards the nadir's vanishing point, so the box's middle column is half the object's
lean (the image offset of its top from its foot) beside the foot: the anchor is moved back by that.
H is the class's typical height: an error dH moves the anchor by about dH / (2 tan(depression)); the
class's ``extent_sigma_m`` covers that and the spread of object sizes. The image's vertical is taken as the
world's (a level-stabilised gimbal).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from services.localization.config import AnchorPoint, AnchorSettings
from shared.geometry.camera import Intrinsics
from shared.geometry.geodesy import geodetic_to_ecef, up_vectors_ecef
from shared.geometry.ground import pixels_to_ground
from shared.geometry.projection import CameraPose
from shared.geometry.surface import Surface

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

EDGE_TO_CENTRE = 0.5
"""Image-edge box coordinates minus this are pixel-centre coordinates."""
MAX_DEPTH_FACTOR = 4.0
"""The footprint depth solved for is kept below this many times the class height."""
DEPTH_ITERATIONS = 30
DEPTH_TOLERANCE_PX = 1e-6


def box_points(boxes: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(centroid, bottom centre, top centre) pixels (N, 2) of boxes (N, 4) x1, y1, x2, y2 in edge coordinates."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    u = 0.5 * (b[:, 0] + b[:, 2]) - EDGE_TO_CENTRE
    centroid = np.column_stack([u, 0.5 * (b[:, 1] + b[:, 3]) - EDGE_TO_CENTRE])
    bottom = np.column_stack([u, b[:, 3] - EDGE_TO_CENTRE])
    top = np.column_stack([u, b[:, 1] - EDGE_TO_CENTRE])
    return centroid, bottom, top


def anchor_pixels(
    boxes: FloatArray,
    anchors: Sequence[AnchorSettings],
    pose: CameraPose,
    intrinsics: Intrinsics,
    surface: Surface,
    max_range_m: float,
) -> FloatArray:
    """The pixel (N, 2) standing for each box's object, by its class's anchor setting."""
    centroid, bottom, top = box_points(boxes)
    out = centroid.copy()
    points = np.array([a.point for a in anchors], dtype=object)
    is_bottom = points == AnchorPoint.BOTTOM
    out[is_bottom] = bottom[is_bottom]
    contact = np.flatnonzero(points == AnchorPoint.CONTACT)
    if contact.size:
        heights = np.array([anchors[int(i)].height_m for i in contact])
        out[contact] = contact_pixels(bottom[contact], top[contact], heights, pose, intrinsics, surface, max_range_m)
    return out


def contact_pixels(
    bottom: FloatArray,
    top: FloatArray,
    heights_m: FloatArray,
    pose: CameraPose,
    intrinsics: Intrinsics,
    surface: Surface,
    max_range_m: float,
) -> FloatArray:
    """Footprint-centre pixels of upright objects from their boxes' bottom and top centres (see module doc).

    Where the bottom centre has no ground fix, the bottom centre itself is returned (and refused later).
    """
    n = bottom.shape[0]
    up_one = bottom - np.array([0.0, 1.0])
    fix = pixels_to_ground(pose, intrinsics, np.vstack([bottom, up_one]), surface, max_range_m)
    ok = fix.valid[:n] & fix.valid[n:]
    out = bottom.copy()
    if not ok.any():
        return out
    idx = np.flatnonzero(ok)
    near = geodetic_to_ecef(fix.lat[idx], fix.lon[idx], fix.h[idx])
    beyond = geodetic_to_ecef(fix.lat[n + idx], fix.lon[n + idx], fix.h[n + idx])
    up = up_vectors_ecef(fix.lat[idx], fix.lon[idx])
    step = beyond - near
    g = step - np.einsum("ij,ij->i", step, up)[:, None] * up
    g /= np.linalg.norm(g, axis=1)[:, None]
    h = heights_m[idx]
    top_v = top[idx, 1]
    centre = pose.ecef()
    to_cam = pose.r_cam_to_ecef()

    def v_of(depth: FloatArray) -> FloatArray:
        corner = near + depth[:, None] * g + h[:, None] * up
        return intrinsics.project_camera((corner - centre) @ to_cam)[:, 1]

    depth = _solve_depth(v_of, top_v, MAX_DEPTH_FACTOR * h)
    foot = near + 0.5 * depth[:, None] * g
    anchor = intrinsics.project_camera((foot - centre) @ to_cam)
    # Verticals lean towards the nadir's vanishing point: the box's middle column is half a lean off the foot.
    head = intrinsics.project_camera((foot + h[:, None] * up - centre) @ to_cam)
    anchor[:, 0] -= 0.5 * (head[:, 0] - anchor[:, 0])
    good = np.all(np.isfinite(anchor), axis=1)
    out[idx[good]] = anchor[good]
    return out


def _solve_depth(v_of: Callable[[FloatArray], FloatArray], target: FloatArray, depth_max: FloatArray) -> FloatArray:
    """Depth D in [0, depth_max] with v(D) = target; v decreases with D (Illinois method, vectorized)."""
    lo = np.zeros_like(target)
    hi = depth_max.copy()
    f_lo = v_of(lo) - target
    f_hi = v_of(hi) - target
    depth = np.where(f_lo <= 0.0, 0.0, hi)  # box no taller than the object itself: bottom centre
    active = (f_lo > 0.0) & (f_hi < 0.0) & np.isfinite(f_hi)
    side = np.zeros_like(target)
    for _ in range(DEPTH_ITERATIONS):
        if not active.any():
            break
        with np.errstate(invalid="ignore", divide="ignore"):
            mid = np.where(active, (lo * f_hi - hi * f_lo) / (f_hi - f_lo), 0.0)
        f_mid = np.where(active, v_of(mid) - target, 0.0)
        depth = np.where(active, mid, depth)
        done = active & (np.abs(f_mid) < DEPTH_TOLERANCE_PX)
        left = active & ~done & (f_mid > 0.0)
        right = active & ~done & (f_mid <= 0.0)
        # Illinois: halve the stale end's value when the same end is kept twice.
        f_hi = np.where(left & (side == 1.0), 0.5 * f_hi, f_hi)
        f_lo = np.where(right & (side == -1.0), 0.5 * f_lo, f_lo)
        lo, f_lo = np.where(left, mid, lo), np.where(left, f_mid, f_lo)
        hi, f_hi = np.where(right, mid, hi), np.where(right, f_mid, f_hi)
        side = np.where(left, 1.0, np.where(right, -1.0, side))
        active &= ~done
    return depth
