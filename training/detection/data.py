"""Training data for the centre-point detector: images held in memory, random scaled crops, heat-map targets."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from tqdm import tqdm

from evaluation.detection.datasets import Sample
from services.detection.classes import PLATFORM_CLASSES
from training.detection.model import OUTPUT_STRIDE

logger = logging.getLogger(__name__)

PAD_VALUE = 114
MIN_SIGMA = 0.5
SIGMA_FRACTION = 0.54 / 6.0
MIN_VISIBLE = 0.4


@dataclass
class Targets:
    """Dense targets of one crop at the output stride."""

    heat: np.ndarray  # [C, h, w] gaussian peaks in [0, 1]
    weight: np.ndarray  # [h, w] 0 inside ignore regions, else 1
    reg: np.ndarray  # [4, h, w] dx, dy, log w, log h (stride units) at object centres
    reg_mask: np.ndarray  # [h, w] 1 at object centres


class CropSampler:
    """Holds a data set's images (grey, or RGB for three channels) and draws augmented square crops with their
    targets."""

    def __init__(self, samples: Sequence[Sample], channels: int, classes: Sequence[str] = PLATFORM_CLASSES):
        self.channels = channels
        self.classes = list(classes)
        self.images: list[np.ndarray] = []
        self.boxes: list[np.ndarray] = []
        self.labels: list[np.ndarray] = []
        self.ignores: list[np.ndarray] = []
        for sample in tqdm(samples, desc="loading images", unit="img"):
            flag = cv2.IMREAD_GRAYSCALE if channels == 1 else cv2.IMREAD_COLOR
            image = cv2.imread(str(sample.image), flag)
            if image is None:
                raise ValueError(f"cannot read {sample.image}")
            if channels == 3:
                image = cv2.cvtColor(image, cv2.COLOR_BGR2RGB)  # the ONNX backend feeds RGB
            objects = [b for b in sample.objects if b.label in self.classes]
            self.images.append(image)
            self.boxes.append(np.array([[b.x1, b.y1, b.x2, b.y2] for b in objects], np.float32).reshape(-1, 4))
            self.labels.append(np.array([self.classes.index(b.label) for b in objects], np.int64))
            self.ignores.append(np.array([[b.x1, b.y1, b.x2, b.y2] for b in sample.ignores], np.float32).reshape(-1, 4))

    def __len__(self) -> int:
        return len(self.images)

    def crop(
        self, index: int, rng: np.random.Generator, size: int, scale: float, jitter: float
    ) -> tuple[np.ndarray, Targets]:
        """An augmented ``size`` x ``size`` crop of image ``index`` (HxWxC uint8) and its targets.

        The image is scaled by ``scale`` times a log-uniform factor in [1/jitter, jitter]; the window is placed
        around a random object two times in three (else anywhere) and kept inside the image where it fits; the
        crop is flipped at random and its contrast jittered.
        """
        image, boxes, labels = self.images[index], self.boxes[index], self.labels[index]
        s = scale * float(np.exp(rng.uniform(-np.log(jitter), np.log(jitter))))
        height, width = image.shape[:2]
        view = size / s
        if len(boxes) and rng.random() < 2 / 3:
            x1, y1, x2, y2 = boxes[rng.integers(len(boxes))]
            left = rng.uniform(min(x2 - view, x1), max(x2 - view, x1))
            top = rng.uniform(min(y2 - view, y1), max(y2 - view, y1))
        else:
            left = rng.uniform(min(0.0, width - view), max(0.0, width - view))
            top = rng.uniform(min(0.0, height - view), max(0.0, height - view))
        left = float(np.clip(left, min(0.0, width - view), max(0.0, width - view)))
        top = float(np.clip(top, min(0.0, height - view), max(0.0, height - view)))
        flip_x, flip_y = bool(rng.random() < 0.5), bool(rng.random() < 0.5)
        ax, ay = (-s if flip_x else s), (-s if flip_y else s)
        bx = size + s * left if flip_x else -s * left
        by = size + s * top if flip_y else -s * top
        # boxes are in edge coordinates (pixel i spans [i, i + 1)), warpAffine maps pixel centres: shift by half
        # a pixel on both sides so that the image moves exactly as the boxes do
        matrix = np.array([[ax, 0.0, bx + 0.5 * ax - 0.5], [0.0, ay, by + 0.5 * ay - 0.5]], np.float32)
        border = (PAD_VALUE,) * 3
        out = cv2.warpAffine(image, matrix, (size, size), flags=cv2.INTER_LINEAR, borderValue=border)
        gain, bias = rng.uniform(0.75, 1.25), rng.uniform(-25, 25)
        out = np.clip(out.astype(np.float32) * gain + bias + (1 - gain) * 128, 0, 255).astype(np.uint8)
        if out.ndim == 2:
            out = out[:, :, None]
        mapped = _transform(boxes, ax, ay, bx, by)
        ignored = _transform(self.ignores[index], ax, ay, bx, by)
        return out, build_targets(mapped, labels, ignored, size, len(self.classes))


def _transform(boxes: np.ndarray, ax: float, ay: float, bx: float, by: float) -> np.ndarray:
    xs = boxes[:, [0, 2]] * ax + bx
    ys = boxes[:, [1, 3]] * ay + by
    return np.stack([xs.min(1), ys.min(1), xs.max(1), ys.max(1)], axis=1).reshape(-1, 4)


def build_targets(boxes: np.ndarray, labels: np.ndarray, ignores: np.ndarray, size: int, num_classes: int) -> Targets:
    """Heat-map, weight and regression targets for boxes in crop pixels (boxes cut by the edge under
    MIN_VISIBLE of their area become ignore regions; the rest are clipped)."""
    g = size // OUTPUT_STRIDE
    heat = np.zeros((num_classes, g, g), np.float32)
    weight = np.ones((g, g), np.float32)
    reg = np.zeros((4, g, g), np.float32)
    reg_mask = np.zeros((g, g), np.float32)
    clipped = np.clip(boxes, 0, size)
    area = np.maximum(boxes[:, 2] - boxes[:, 0], 1e-6) * np.maximum(boxes[:, 3] - boxes[:, 1], 1e-6)
    visible = (clipped[:, 2] - clipped[:, 0]).clip(0) * (clipped[:, 3] - clipped[:, 1]).clip(0) / area
    for box in np.concatenate([ignores, clipped[(visible > 0) & (visible < MIN_VISIBLE)]]):
        x1, y1, x2, y2 = (np.clip(box / OUTPUT_STRIDE, 0, g)).tolist()
        weight[int(np.floor(y1)) : int(np.ceil(y2)), int(np.floor(x1)) : int(np.ceil(x2))] = 0.0
    keep = visible >= MIN_VISIBLE
    clipped, labels = clipped[keep], labels[keep]
    order = np.argsort(-(clipped[:, 2] - clipped[:, 0]) * (clipped[:, 3] - clipped[:, 1]))
    yy, xx = np.mgrid[0:g, 0:g].astype(np.float32)
    for i in order:
        x1, y1, x2, y2 = clipped[i] / OUTPUT_STRIDE
        w, h = max(x2 - x1, 1e-3), max(y2 - y1, 1e-3)
        cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
        ix, iy = min(int(cx), g - 1), min(int(cy), g - 1)
        sx, sy = max(SIGMA_FRACTION * w, MIN_SIGMA), max(SIGMA_FRACTION * h, MIN_SIGMA)
        r = int(np.ceil(3 * max(sx, sy)))
        ya, yb, xa, xb = max(iy - r, 0), min(iy + r + 1, g), max(ix - r, 0), min(ix + r + 1, g)
        dx, dy = xx[ya:yb, xa:xb] - ix, yy[ya:yb, xa:xb] - iy
        peak = np.exp(-(dx**2) / (2 * sx**2) - dy**2 / (2 * sy**2))
        channel = heat[labels[i], ya:yb, xa:xb]
        np.maximum(channel, peak, out=channel)
        weight[iy, ix] = 1.0
        reg[:, iy, ix] = (cx - ix, cy - iy, np.log(w), np.log(h))
        reg_mask[iy, ix] = 1.0
    return Targets(heat, weight, reg, reg_mask)
