"""ONNX RetinaNet backend: box-regression and class-logit heads over per-level anchors, decoded here.

Accepted outputs: either two tensors over all anchors, ``[B, N, 4]`` deltas and ``[B, N, C]`` logits (levels
concatenated smallest stride first, as torchvision's heads return them), or one pair per level,
``[B, A*4, H, W]`` and ``[B, A*C, H, W]``. Anchors follow torchvision: per location, for each aspect ratio
(h/w) each size; locations row-major; level order smallest stride first.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from services.detection.onnx_detector import Candidates, OnnxDetector
from services.detection.onnx_model import OnnxModel
from services.detection.preprocess import PreprocessConfig

logger = logging.getLogger(__name__)

DEFAULT_SIZES: list[list[float]] = [
    [32, 40, 50],
    [64, 80, 101],
    [128, 161, 203],
    [256, 322, 406],
    [512, 645, 812],
]
"""torchvision RetinaNet anchor sizes (three octave scales) for P3..P7."""
BOX_DELTA_CLIP = math.log(1000.0 / 16)
IMAGENET_PREPROCESS = PreprocessConfig(mean=(0.485, 0.456, 0.406), std=(0.229, 0.224, 0.225), pad_value=0, size=None)
_BOX_WORDS = ("box", "bbox", "reg", "delta", "loc")
_CLS_WORDS = ("cls", "class", "score", "logit", "conf")


class RetinaNetConfig(BaseModel):
    """An ONNX RetinaNet model and its anchor scheme; everything but ``model`` is optional."""

    model_config = ConfigDict(extra="forbid")

    model: Path = Field(title="Path of the .onnx file")
    classes: list[str] | None = Field(default=None, title="Class names by id (default: model metadata 'names')")
    strides: list[int] = Field(default=[8, 16, 32, 64, 128], title="Stride of each pyramid level, smallest first")
    sizes: list[list[float]] = Field(default=DEFAULT_SIZES, title="Anchor sizes (pixels) per level")
    aspect_ratios: list[float] = Field(default=[0.5, 1.0, 2.0], title="Anchor aspect ratios (height / width)")
    anchor_offset: float = Field(default=0.0, title="Anchor centre offset in strides (torchvision 0, others 0.5)")
    round_anchors: bool = Field(default=True, title="Round base anchors to whole pixels (torchvision)")
    box_weights: tuple[float, float, float, float] = Field(
        default=(1.0, 1.0, 1.0, 1.0), title="Weights (wx, wy, ww, wh) dividing the deltas (dx, dy, dw, dh)"
    )
    logits: bool = Field(default=True, title="Class outputs are logits (apply sigmoid); False if probabilities")
    score_threshold: float = Field(default=0.3, ge=0.0, le=1.0, title="Minimum score")
    nms_iou: float = Field(default=0.5, gt=0.0, le=1.0, title="NMS IoU")
    pre_nms_top_k: int = Field(default=1000, ge=1, title="Best candidates per image kept before NMS")
    max_detections: int = Field(default=300, ge=1, title="Most detections per image")
    class_agnostic_nms: bool = Field(default=False, title="Let boxes of different classes suppress each other")
    threads: int | None = Field(default=None, ge=1, title="onnxruntime intra-op threads (default: all cores)")
    preprocess: PreprocessConfig = Field(default=IMAGENET_PREPROCESS, title="Letterbox and normalisation")


def base_anchors(sizes: list[float], ratios: list[float], rounded: bool) -> np.ndarray:
    """Anchors [A, 4] centred on 0: for each ratio (h/w), each size."""
    size = np.asarray(sizes, np.float64)
    h_ratio = np.sqrt(np.asarray(ratios, np.float64))
    w_ratio = 1.0 / h_ratio
    ws = (w_ratio[:, None] * size[None, :]).ravel()
    hs = (h_ratio[:, None] * size[None, :]).ravel()
    anchors = np.stack([-ws, -hs, ws, hs], axis=1) / 2
    return np.round(anchors) if rounded else anchors


def level_anchors(base: np.ndarray, stride: float, height: int, width: int, offset: float) -> np.ndarray:
    """Anchors [H*W*A, 4] of one level: locations row-major, the A base anchors at each."""
    xs = (np.arange(width) + offset) * stride
    ys = (np.arange(height) + offset) * stride
    sy, sx = np.meshgrid(ys, xs, indexing="ij")
    shifts = np.stack([sx.ravel(), sy.ravel(), sx.ravel(), sy.ravel()], axis=1)
    return (shifts[:, None, :] + base[None, :, :]).reshape(-1, 4)


def decode_deltas(deltas: np.ndarray, anchors: np.ndarray, weights: tuple[float, float, float, float]) -> np.ndarray:
    """Boxes (x1, y1, x2, y2) from (dx, dy, dw, dh) deltas against anchors, the standard R-CNN coding."""
    wx, wy, ww, wh = weights
    widths = anchors[:, 2] - anchors[:, 0]
    heights = anchors[:, 3] - anchors[:, 1]
    cx = anchors[:, 0] + 0.5 * widths
    cy = anchors[:, 1] + 0.5 * heights
    dx, dy = deltas[:, 0] / wx, deltas[:, 1] / wy
    dw = np.minimum(deltas[:, 2] / ww, BOX_DELTA_CLIP)
    dh = np.minimum(deltas[:, 3] / wh, BOX_DELTA_CLIP)
    pcx, pcy = dx * widths + cx, dy * heights + cy
    pw, ph = np.exp(dw) * widths, np.exp(dh) * heights
    return np.stack([pcx - 0.5 * pw, pcy - 0.5 * ph, pcx + 0.5 * pw, pcy + 0.5 * ph], axis=1)


def _is_box_name(name: str) -> bool | None:
    lowered = name.lower()
    if any(w in lowered for w in _BOX_WORDS):
        return True
    if any(w in lowered for w in _CLS_WORDS):
        return False
    return None


def box_output_first(names: tuple[str, str], widths: tuple[int, int]) -> bool:
    """Whether the first of two outputs is the box regression: by name (box/bbox/reg/delta/loc vs
    cls/class/score/logit/conf), else the one whose box dimension (``widths``) is 4, else the first."""
    flags = (_is_box_name(names[0]), _is_box_name(names[1]))
    if flags[0] is not None and flags[0] != flags[1]:
        return flags[0]
    if flags[1] is not None and flags[0] is None:
        return not flags[1]
    return widths[0] == 4 or widths[1] != 4


class RetinaNetDetector(OnnxDetector):
    """A RetinaNet ONNX model (heads only; anchors and decoding here) run by onnxruntime."""

    def __init__(self, config: RetinaNetConfig, name: str | None = None) -> None:
        if len(config.sizes) != len(config.strides):
            raise ValueError("RetinaNet config needs one list of anchor sizes per stride")
        model = OnnxModel(config.model, threads=config.threads)
        super().__init__(
            model,
            name=name or config.model.stem,
            classes=config.classes or model.names() or [],
            preprocess=config.preprocess,
            score_threshold=config.score_threshold,
            nms_iou=config.nms_iou,
            max_detections=config.max_detections,
            class_agnostic_nms=config.class_agnostic_nms,
        )
        self.config = config
        self.bases = [base_anchors(s, config.aspect_ratios, config.round_anchors) for s in config.sizes]
        self.per_location = len(config.aspect_ratios) * len(config.sizes[0])
        self._anchor_cache: dict[tuple[int, ...], np.ndarray] = {}

    def _anchors(self, grids: list[tuple[int, int]], input_hw: tuple[int, int]) -> np.ndarray:
        key = (*input_hw, *(v for g in grids for v in g))
        if key not in self._anchor_cache:
            parts = [
                level_anchors(base, stride, h, w, self.config.anchor_offset)
                for base, stride, (h, w) in zip(self.bases, self.config.strides, grids, strict=True)
            ]
            self._anchor_cache[key] = np.concatenate(parts)
        return self._anchor_cache[key]

    def _split(self, outputs: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, list[tuple[int, int]] | None]:
        """(deltas [B, N, 4], logits [B, N, C], grid sizes if the outputs were per level)."""
        names = self.model.output_names
        if len(outputs) == 2 and all(o.ndim == 3 for o in outputs):
            first = box_output_first((names[0], names[1]), (outputs[0].shape[2], outputs[1].shape[2]))
            deltas, logits = (outputs[0], outputs[1]) if first else (outputs[1], outputs[0])
            return deltas, logits, None
        levels: dict[tuple[int, int], list[tuple[str, np.ndarray]]] = {}
        for name, out in zip(names, outputs, strict=True):
            levels.setdefault((out.shape[2], out.shape[3]), []).append((name, out))
        grids = sorted(levels, key=lambda hw: -hw[0] * hw[1])
        a = self.per_location
        deltas_l, logits_l = [], []
        for hw in grids:
            pair = levels[hw]
            if len(pair) != 2:
                raise ValueError(f"expected a box and a class output at grid {hw}, got {len(pair)}")
            (n0, o0), (n1, o1) = pair
            box, cls = (o0, o1) if box_output_first((n0, n1), (o0.shape[1] // a, o1.shape[1] // a)) else (o1, o0)
            b, _, h, w = box.shape
            deltas_l.append(box.reshape(b, a, 4, h, w).transpose(0, 3, 4, 1, 2).reshape(b, -1, 4))
            logits_l.append(cls.reshape(b, a, -1, h, w).transpose(0, 3, 4, 1, 2).reshape(b, h * w * a, -1))
        return np.concatenate(deltas_l, axis=1), np.concatenate(logits_l, axis=1), grids

    def candidates(self, outputs: list[np.ndarray], input_hw: tuple[int, int]) -> list[Candidates]:
        """Decode deltas against the anchors; every class above threshold is a candidate (multi-label)."""
        deltas, logits, grids = self._split(outputs)
        if grids is None:
            grids = [(math.ceil(input_hw[0] / s), math.ceil(input_hw[1] / s)) for s in self.config.strides]
        anchors = self._anchors(grids, input_hw)
        if len(anchors) != deltas.shape[1]:
            raise ValueError(
                f"model gives {deltas.shape[1]} anchors, the configured scheme {len(anchors)} for input {input_hw}"
            )
        scores = 1.0 / (1.0 + np.exp(-logits.astype(np.float64))) if self.config.logits else logits.astype(np.float64)
        if not self.classes:
            self.classes = tuple(str(i) for i in range(scores.shape[-1]))
        found = []
        for i in range(deltas.shape[0]):
            rows, cols = np.nonzero(scores[i] >= self.score_threshold)
            picked = scores[i][rows, cols]
            top = np.argsort(-picked, kind="stable")[: self.config.pre_nms_top_k]
            rows, cols, picked = rows[top], cols[top], picked[top]
            boxes = decode_deltas(deltas[i][rows].astype(np.float64), anchors[rows], self.config.box_weights)
            found.append(Candidates(boxes, picked, cols.astype(np.int64)))
        return found
