"""Render one camera frame of the world (RGB or thermal) with its per-object ground truth.

Pipeline: ground (texture pyramid sampled through the ground maps, lens distortion included), sky and haze,
cast shadows, then every visible face of every box (buildings, actors) far to near, with an object-id
buffer for occlusion; then sensor effects. Objects are projected with ``shared.geometry`` (world to camera,
Brown-Conrady), the same functions localization inverts.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from services.sim.world.groundview import GroundNodes, GroundView
from services.sim.world.rig import CameraSpec, CameraView
from services.sim.world.scene import World, WorldState
from services.sim.world.sensor import NoiseBank, ThermalResponse, motion_blur
from services.sim.world.shapes import (
    Boxes,
    Face,
    actor_boxes,
    building_boxes,
    concat,
    frustum_planes,
    map_to_camera,
    place_points,
    visible_faces,
)
from services.sim.world.texture import DETAIL_RES_M, THERMAL_RES_FACTOR, sun_vector
from services.sim.world.truth import ObjectTruth, object_truths

logger = logging.getLogger(__name__)

SHIFT = 4
SCALE = float(1 << SHIFT)
NIGHT_GAIN = 0.13
DAY_SKY_BGR = (236, 208, 172)
NIGHT_SKY_BGR = (22, 14, 10)
HAZE_BGR = np.array([205, 200, 192], dtype=np.float32)
HAZE_RANGE_M = 2500.0
THERMAL_PATH_M = 3000.0
SHADOW_GAIN = 0.55
HEADLIGHT_BGR = (235, 245, 255)
TAILLIGHT_BGR = (40, 40, 230)
DETAIL_MAX_FOOTPRINT_M = 0.16
LOD_BIAS = -0.5
"""Level-of-detail bias: sample half a pyramid level sharper than the pixel footprint."""


class RenderOptions(BaseModel):
    """What to simulate in a frame besides the geometry."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    night: bool = Field(False, title="Night (dark, noisy RGB; cooler thermal background)")
    sensor_noise: bool = Field(True, title="Add sensor noise")
    noise_sigma: float | None = Field(None, ge=0.0, le=50.0, title="RGB noise std (DN); default by day/night")
    motion_blur: bool = Field(False, title="Blur along the image motion during the exposure")
    exposure_s: float = Field(0.01, gt=0.0, le=0.2, title="Exposure time (s) for motion blur")
    shadows: bool = Field(True, title="Cast sun shadows (day)")


@dataclass
class RenderResult:
    """A rendered frame, its ground truth and the object-id buffer (0 = ground/sky, k = object k - 1)."""

    image: np.ndarray
    truths: list[ObjectTruth]
    ids: np.ndarray


class Renderer:
    """Renders views of one camera of a world."""

    def __init__(self, world: World, spec: CameraSpec, step: int = 16, seed: int = 0) -> None:
        self.world = world
        self.spec = spec
        self.ground = GroundView(world, step)
        self.thermal = spec.modality == "thermal"
        channels = 1 if self.thermal else 3
        self.noise = NoiseBank(spec.height, spec.width, channels, seed)
        self.response = ThermalResponse(spec.height, spec.width, seed) if self.thermal else None
        self._buildings: dict[bool, Boxes] = {}
        self._detail_tiles: dict[tuple[int, float], np.ndarray] = {}

    def render(
        self,
        view: CameraView,
        state: WorldState,
        options: RenderOptions,
        frame_seed: int = 0,
        blur_px: tuple[float, float] = (0.0, 0.0),
    ) -> RenderResult:
        """Render ``state`` seen in ``view``; ``blur_px`` is the image motion during the exposure."""
        nodes = self.ground.nodes(view)
        night = options.night
        sky = nodes.upsample(nodes.horizon) < 0 if nodes.has_sky else None
        image = self._thermal_ground(nodes, night, sky) if self.thermal else self._rgb_ground(nodes, night, sky)
        n_actors = len(state.actors)
        buildings = self._buildings.get(night)
        if buildings is None:  # a world's actor count never changes, so owner ids stay valid
            buildings = self._buildings[night] = building_boxes(self.world, night, n_actors)
        boxes = concat(actor_boxes(self.world, state, night), buildings)
        sun_cam = view.pose.R_cam_to_ned.T @ _enu_to_ned(sun_vector())
        if options.shadows and not night and len(boxes.owner):
            self._shadows(image, view, boxes, sun_cam)
        cam = map_to_camera(self.world, view.pose, boxes.corners)
        faces = visible_faces(cam, frustum_planes(view.intrinsics))
        ids = np.zeros((self.spec.height, self.spec.width), dtype=np.uint16)
        projected = _project_all(view, [f.polygon for f in faces])
        self._draw(image, ids, faces, projected, boxes, sun_cam, night)
        if night and not self.thermal:
            self._lights(image, ids, view, state)
        truths = object_truths(self.world, view, state, faces, projected, boxes, ids)
        image = self._finish(image, options, frame_seed, blur_px, sky)
        return RenderResult(image=image, truths=truths, ids=ids)

    # --- ground -------------------------------------------------------------------------------

    def _rgb_ground(self, nodes: GroundNodes, night: bool, sky: np.ndarray | None) -> np.ndarray:
        tex = self.world.textures
        uv = self._texture_uv(nodes, tex.res)
        lod = nodes.log2_footprint - math.log2(tex.res) + LOD_BIAS
        image = _sample_pyramid(tex.albedo, uv, lod, nodes)
        fp = 2.0 ** nodes.ground_stat(nodes.log2_footprint, 50)
        if fp < DETAIL_MAX_FOOTPRINT_M:
            image = self._detail(image, uv, fp, tex.res)
        if nodes.ground_stat(nodes.range_m, 95) > 400.0:
            image = _haze(image, nodes)
        if night:
            image = cv2.convertScaleAbs(image, alpha=NIGHT_GAIN)
        if sky is not None:
            image[sky] = NIGHT_SKY_BGR if night else DAY_SKY_BGR
        return image

    def _texture_uv(self, nodes: GroundNodes, res: float) -> np.ndarray:
        tex = self.world.textures
        u0 = (nodes.x - tex.x_min) / res - 0.5
        v0 = (tex.y_max - nodes.y) / res - 0.5
        return nodes.upsample(u0, v0)

    def _detail(self, image: np.ndarray, uv: np.ndarray, fp: float, res: float) -> np.ndarray:
        """Modulate the ground by a tileable fine-grain texture, faded out as the footprint grows."""
        detail = self.world.textures.detail
        level = int(np.clip(round(math.log2(max(fp, DETAIL_RES_M) / DETAIL_RES_M)), 0, len(detail) - 1))
        fade = round(float(np.clip((math.log2(DETAIL_MAX_FOOTPRINT_M) - math.log2(fp)) / 1.5, 0.0, 1.0)), 1)
        if fade < 0.15:
            return image
        key = (level, fade)
        tile = self._detail_tiles.get(key)
        if tile is None:
            grey = cv2.addWeighted(detail[level], fade, np.full_like(detail[level], 128), 1.0 - fade, 0.0)
            tile = self._detail_tiles[key] = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
        scale = res / (DETAIL_RES_M * (1 << level))
        d = cv2.remap(tile, uv * scale, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
        return cv2.multiply(image, d, scale=1.0 / 128.0)

    def _thermal_ground(self, nodes: GroundNodes, night: bool, sky: np.ndarray | None) -> np.ndarray:
        tex = self.world.textures
        pyramid = tex.thermal(night)
        res = tex.res * THERMAL_RES_FACTOR
        uv = self._texture_uv(nodes, res)
        temp = _sample_pyramid(pyramid, uv, nodes.log2_footprint - math.log2(res) + LOD_BIAS, nodes)
        air = 10.0 if night else 20.0
        tau = nodes.upsample(np.exp(-nodes.range_m / THERMAL_PATH_M))
        temp = temp * tau + air * (1.0 - tau)
        if sky is not None:
            temp[sky] = -12.0 if night else -4.0
        return temp.astype(np.float32)

    # --- objects ------------------------------------------------------------------------------

    def _shadows(self, image: np.ndarray, view: CameraView, boxes: Boxes, sun_cam: np.ndarray) -> None:
        sun = sun_vector()
        drop = -sun[:2] / sun[2]
        c = boxes.corners
        ground_h = c[:, 0:1, 2]
        rel = c[..., 2] - ground_h
        flat = c.copy()
        flat[..., 0] += drop[0] * rel
        flat[..., 1] += drop[1] * rel
        flat[..., 2] = ground_h
        cam = map_to_camera(self.world, view.pose, flat)
        mask: np.ndarray = np.zeros(image.shape[:2], dtype=np.uint8)
        planes = frustum_planes(view.intrinsics)
        keep = [
            b
            for b in range(len(cam))
            if not (cam[b, :, 2] <= 0.5).any() and not ((cam[b] @ planes[1:].T) < 0).all(axis=0).any()
        ]
        for px in _project_all(view, [cam[b] for b in keep]):
            if px is None:
                continue
            hull = cv2.convexHull(np.round(px * SCALE).astype(np.int32))
            cv2.fillConvexPoly(mask, hull, 255, cv2.LINE_8, SHIFT)
        if self.thermal:
            image[mask > 0] -= 3.0
        else:
            ys, xs = np.nonzero(mask[::4, ::4])
            if len(ys):
                height, width = mask.shape[:2]
                y0, y1 = max(0, ys.min() * 4 - 4), min(height, ys.max() * 4 + 5)
                x0, x1 = max(0, xs.min() * 4 - 4), min(width, xs.max() * 4 + 5)
                roi, mroi = image[y0:y1, x0:x1], mask[y0:y1, x0:x1]
                dark = cv2.convertScaleAbs(roi, alpha=SHADOW_GAIN)
                cv2.copyTo(dark, mroi, roi)

    def _draw(
        self,
        image: np.ndarray,
        ids: np.ndarray,
        faces: list[Face],
        projected: list[np.ndarray | None],
        boxes: Boxes,
        sun_cam: np.ndarray,
        night: bool,
    ) -> None:
        for face, px in zip(faces, projected, strict=True):
            if px is None:
                continue
            pts = np.round(px * SCALE).astype(np.int32)
            b = face.box
            if self.thermal:
                top = face.face == 1
                value: float | tuple[float, ...] = float(boxes.temp_c[b] + (2.5 if top and not night else 0.0))
            else:
                light = 0.45 + 0.55 * max(0.0, -float(face.normal @ sun_cam)) if not night else 1.0
                gain = light * (NIGHT_GAIN if night else 1.0)
                value = tuple(float(min(255.0, c * gain)) for c in boxes.bgr[b])
            cv2.fillConvexPoly(image, pts, value, cv2.LINE_AA if not self.thermal else cv2.LINE_8, SHIFT)
            cv2.fillConvexPoly(ids, pts, int(boxes.owner[b]) + 1, cv2.LINE_8, SHIFT)

    def _lights(self, image: np.ndarray, ids: np.ndarray, view: CameraView, state: WorldState) -> None:
        """Head and tail lights of running vehicles, where the lamp itself is visible."""
        cars = [(i, st) for i, st in enumerate(state.actors) if st.category.value == "vehicle" and st.active]
        if not cars:
            return
        local, centre, yaw, ground = [], [], [], []
        for _, st in cars:
            hl, hw = st.length / 2 + 0.02, st.width / 2
            local.append(
                [
                    [hl, 0.7 * hw, 0.65],
                    [hl, -0.7 * hw, 0.65],
                    [-hl, 0.75 * hw, 0.8],
                    [-hl, -0.75 * hw, 0.8],
                    [0.0, 0.0, 0.65],
                ]
            )
            centre.append((st.x, st.y))
            yaw.append(st.yaw_map_rad)
            ground.append(st.h)
        pts = place_points(np.array(centre), np.array(yaw), np.array(ground), np.array(local, dtype=np.float64))
        cam = map_to_camera(self.world, view.pose, pts)
        h, w = ids.shape
        for k, (i, _) in enumerate(cars):
            body_c = cam[k, 4]
            for lamp, colour in ((0, HEADLIGHT_BGR), (1, HEADLIGHT_BGR), (2, TAILLIGHT_BGR), (3, TAILLIGHT_BGR)):
                p = cam[k, lamp]
                outward = p - body_c
                if p[2] <= 0.5 or float(outward @ -p) <= 0:
                    continue
                px = view.intrinsics.project_camera(p[None, :])[0]
                if not np.isfinite(px).all():
                    continue
                u, v = round(float(px[0])), round(float(px[1]))
                if not (0 <= u < w and 0 <= v < h) or ids[v, u] != i + 1:
                    continue
                radius = max(1, round(0.14 * view.intrinsics.fx / float(p[2])))
                cv2.circle(image, (u, v), radius, colour, -1, cv2.LINE_AA)

    # --- sensor -------------------------------------------------------------------------------

    def _finish(
        self,
        image: np.ndarray,
        options: RenderOptions,
        frame_seed: int,
        blur_px: tuple[float, float],
        sky: np.ndarray | None,
    ) -> np.ndarray:
        if options.motion_blur:
            image = motion_blur(image, *blur_px)
        if self.thermal:
            assert self.response is not None
            return self.response.counts(image, frame_seed, options.sensor_noise, sky)
        if options.sensor_noise:
            sigma = options.noise_sigma if options.noise_sigma is not None else (7.0 if options.night else 2.0)
            image = self.noise.add(image, sigma, frame_seed)
        return image


def _enu_to_ned(v: np.ndarray) -> np.ndarray:
    return np.array([v[1], v[0], -v[2]])


def _sample_pyramid(pyramid: list[np.ndarray], uv: np.ndarray, lod_nodes: np.ndarray, nodes: GroundNodes) -> np.ndarray:
    """Sample a raster pyramid at per-pixel level of detail, blending adjacent levels (trilinear).

    Each level is only sampled on the image rows where some pixel needs it; coarser levels are blended in
    with weight clip(lod - (level - 1), 0, 1), so every pixel ends as the mix of its two nearest levels.
    """
    top = len(pyramid) - 1
    lod_n = np.clip(lod_nodes, 0.0, float(top))
    lo, hi = int(np.floor(lod_n.min())), int(np.ceil(lod_n.max()))
    if lo == hi:
        return _remap(pyramid[lo], uv, lo)
    h = uv.shape[0]
    step = nodes.grid.step
    lod = np.clip(nodes.upsample(lod_n), 0.0, float(top))
    out = np.empty(uv.shape[:2] + pyramid[0].shape[2:], dtype=pyramid[0].dtype)
    for level in range(lo, hi + 1):
        rows = np.flatnonzero(((lod_n > level - 1) & (lod_n < level + 1)).any(axis=1))
        if rows.size == 0:
            continue
        r0 = max(0, int(rows.min() - 1) * step)
        r1 = min(h, int(rows.max() + 1) * step + 1)
        sample = _remap(pyramid[level], uv[r0:r1], level)
        if level == lo:
            out[r0:r1] = sample
            continue
        w = np.clip(lod[r0:r1] - (level - 1), 0.0, 1.0)
        out[r0:r1] = cv2.blendLinear(out[r0:r1], sample, 1.0 - w, w)
    return out


def _remap(raster: np.ndarray, uv0: np.ndarray, level: int) -> np.ndarray:
    uv = uv0 if level == 0 else (uv0 + 0.5) * (1.0 / (1 << level)) - 0.5
    return cv2.remap(raster, uv, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)


def _project_all(view: CameraView, polygons: list[np.ndarray]) -> list[np.ndarray | None]:
    """Distorted pixels of each camera-frame polygon (one projection call); None where any vertex has none."""
    if not polygons:
        return []
    px = view.intrinsics.project_camera(np.vstack(polygons))
    out: list[np.ndarray | None] = []
    start = 0
    for poly in polygons:
        part = px[start : start + len(poly)]
        start += len(poly)
        out.append(part if np.isfinite(part).all() else None)
    return out


def _haze(image: np.ndarray, nodes: GroundNodes) -> np.ndarray:
    alpha = 1.0 - np.exp(-nodes.range_m / HAZE_RANGE_M)
    a = nodes.upsample(alpha)[..., None]
    return cv2.convertScaleAbs(image.astype(np.float32) * (1.0 - a) + HAZE_BGR * a)
