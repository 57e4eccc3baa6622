"""Synthetic tracking sequences: textured rectangles moving over a textured ground, seen by a moving camera.

The camera maps the ground to the image by a zoom ``s`` and an offset ``(ox, oy)``: ``image = s * (world - o)``.
Boxes are exact, so the sequences serve as ground truth for tests, evaluation and benchmarks.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import cv2
import numpy as np

from services.tracking.boxes import Box, ScoredBox

logger = logging.getLogger(__name__)

CameraPose = tuple[float, float, float]
CameraPath = Callable[[int], CameraPose]


@dataclass(frozen=True)
class MovingObject:
    """A rectangle of ``size`` (world pixels) starting at ``start`` (top-left) and moving by ``velocity``."""

    label: str
    size: tuple[float, float]
    start: tuple[float, float]
    velocity: tuple[float, float]
    hue: int


@dataclass
class Sequence:
    """Rendered frames and, per object id, its box in every frame (None when out of view)."""

    frames: list[np.ndarray]
    boxes: dict[int, list[Box | None]]
    labels: dict[int, str]
    camera: list[CameraPose] = field(default_factory=list)

    def truth(self, t: int) -> list[tuple[Box, str]]:
        """The boxes in view in frame ``t`` with their labels."""
        seen = []
        for oid, track in self.boxes.items():
            box = track[t]
            if box is not None:
                seen.append((box, self.labels[oid]))
        return seen

    def mot_rows(self) -> np.ndarray:
        """Ground truth as MOT rows: frame (1-based), id, x, y, w, h."""
        rows = [
            (t + 1, oid, *box) for oid, track in self.boxes.items() for t, box in enumerate(track) if box is not None
        ]
        return np.array(sorted(rows), dtype=np.float64).reshape(-1, 6)


def static_camera(_t: int) -> CameraPose:
    """A camera that does not move."""
    return (0.0, 0.0, 1.0)


def shaking_camera(amplitude: float = 12.0, period: float = 14.0, zoom: float = 0.04) -> CameraPath:
    """A UAV camera that sways left-right and up-down and breathes in zoom (fast, changing direction)."""

    def pose(t: int) -> CameraPose:
        phase = 2.0 * math.pi * t / period
        return (
            amplitude * math.sin(phase) + 0.8 * t,
            0.6 * amplitude * math.sin(1.7 * phase + 0.5),
            1.0 + zoom * math.sin(0.5 * phase),
        )

    return pose


def ground_texture(width: int, height: int, rng: np.random.Generator) -> np.ndarray:
    """A colourful low-contrast ground with corners for optical flow."""
    noise = rng.integers(0, 256, size=(height // 4 + 1, width // 4 + 1, 3), dtype=np.uint8)
    ground = cv2.resize(noise, (width, height), interpolation=cv2.INTER_CUBIC)
    ground = cv2.GaussianBlur(ground, (0, 0), 1.5)
    return (0.45 * ground + 60).astype(np.uint8)


def object_texture(width: int, height: int, hue: int, rng: np.random.Generator) -> np.ndarray:
    """A saturated patch of one hue with a smooth random brightness pattern and a dark border."""
    hsv = np.empty((height, width, 3), dtype=np.uint8)
    hsv[..., 0] = hue % 180
    hsv[..., 1] = 200
    blobs = rng.uniform(0, 1, size=(max(2, height // 2), max(2, width // 2)))
    value = cv2.resize(blobs, (width, height), interpolation=cv2.INTER_CUBIC)
    hsv[..., 2] = np.clip(110 + 140 * value, 0, 255).astype(np.uint8)
    patch = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)
    cv2.rectangle(patch, (0, 0), (width - 1, height - 1), (20, 20, 20), 1)
    return patch


def render(
    objects: list[MovingObject],
    *,
    width: int = 160,
    height: int = 120,
    n_frames: int = 40,
    camera: CameraPath = static_camera,
    seed: int = 0,
) -> Sequence:
    """Render ``n_frames`` frames; later objects are drawn over earlier ones."""
    rng = np.random.default_rng(seed)
    margin = 200
    ground = ground_texture(width + 2 * margin, height + 2 * margin, rng)
    textures: dict[int, np.ndarray] = {}
    seq = Sequence(frames=[], boxes={i: [] for i in range(1, len(objects) + 1)}, labels={})
    for oid, obj in enumerate(objects, start=1):
        seq.labels[oid] = obj.label
        textures[oid] = object_texture(round(obj.size[0]), round(obj.size[1]), obj.hue, rng)
    for t in range(n_frames):
        ox, oy, s = camera(t)
        seq.camera.append((ox, oy, s))
        warp = np.array([[s, 0.0, -s * (ox + margin)], [0.0, s, -s * (oy + margin)]])
        frame = cv2.warpAffine(ground, warp, (width, height), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        for oid, obj in enumerate(objects, start=1):
            wx, wy = obj.start[0] + obj.velocity[0] * t, obj.start[1] + obj.velocity[1] * t
            x0, y0 = round(s * (wx - ox)), round(s * (wy - oy))
            w, h = max(2, round(s * obj.size[0])), max(2, round(s * obj.size[1]))
            seq.boxes[oid].append(_paste(frame, cv2.resize(textures[oid], (w, h)), x0, y0))
        seq.frames.append(frame)
    return seq


def _paste(frame: np.ndarray, patch: np.ndarray, x0: int, y0: int) -> Box | None:
    """Draw ``patch`` with its top-left at (x0, y0); return the visible box, or None when out of view."""
    h, w = patch.shape[:2]
    fx0, fy0 = max(0, x0), max(0, y0)
    fx1, fy1 = min(frame.shape[1], x0 + w), min(frame.shape[0], y0 + h)
    if fx1 - fx0 < 2 or fy1 - fy0 < 2:
        return None
    frame[fy0:fy1, fx0:fx1] = patch[fy0 - y0 : fy1 - y0, fx0 - x0 : fx1 - x0]
    return (float(fx0), float(fy0), float(fx1 - fx0), float(fy1 - fy0))


def single_target(n_frames: int = 40, width: int = 160, height: int = 120, seed: int = 0) -> Sequence:
    """One 30 x 24 target crossing the frame diagonally at about 1.5 pixels a frame."""
    target = MovingObject("vehicle", (30, 24), (25, 20), (1.6, 1.2), hue=110)
    return render([target], width=width, height=height, n_frames=n_frames, seed=seed)


def crossing(n_frames: int = 60, camera: CameraPath = static_camera, seed: int = 0) -> Sequence:
    """Two people-sized targets crossing each other, and a third one apart, on a 320 x 240 view."""
    objects = [
        MovingObject("person", (22, 40), (30, 100), (3.2, 0.4), hue=0),
        MovingObject("person", (22, 40), (250, 110), (-3.2, -0.2), hue=60),
        MovingObject("vehicle", (40, 28), (120, 20), (1.0, 0.0), hue=120),
    ]
    return render(objects, width=320, height=240, n_frames=n_frames, camera=camera, seed=seed)


def simulated_detections(
    truth: Iterable[tuple[Box, str]],
    size: tuple[int, int],
    rng: np.random.Generator,
    *,
    jitter: float = 0.04,
    miss_rate: float = 0.05,
    low_score_rate: float = 0.1,
    false_alarms: float = 0.05,
) -> list[ScoredBox]:
    """A stand-in detector for one frame of ``size`` (width, height) given its true boxes and labels.

    Each box is jittered by ``jitter`` of its size, missed with ``miss_rate``, reported with a low score
    with ``low_score_rate``; a false alarm appears with probability ``false_alarms``.
    """
    found = []
    for box, label in truth:
        if rng.random() < miss_rate:
            continue
        w, h = box[2], box[3]
        x, y, w2, h2 = (float(v) for v in np.asarray(box) + rng.normal(0.0, jitter, 4) * np.array([w, h, w, h]))
        weak = rng.random() < low_score_rate
        score = float(rng.uniform(0.2, 0.45) if weak else rng.uniform(0.6, 0.95))
        found.append(ScoredBox((x, y, max(1.0, w2), max(1.0, h2)), label, score))
    if rng.random() < false_alarms:
        fx, fy = rng.uniform(0, size[0] - 16), rng.uniform(0, size[1] - 16)
        found.append(ScoredBox((float(fx), float(fy), 16.0, 16.0), "person", float(rng.uniform(0.5, 0.7))))
    return found
