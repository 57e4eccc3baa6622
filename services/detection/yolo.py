"""ONNX YOLO backend: one decoder for the YOLOv3/v5 and YOLOv8/v11 output layouts, found from output shapes.

Layouts (B batch, N boxes, C classes, boxes as cx, cy, w, h in input pixels):

- ``yolov5``: ``[B, N, 5 + C]`` = box, objectness, class scores (decoded by the exported graph; YOLOv3/v5/v7).
- ``yolov8``: ``[B, 4 + C, N]`` = box, class scores, no objectness (YOLOv8/v9/v11); ``yolov8_transposed`` is
  ``[B, N, 4 + C]``.
- ``grid``: raw anchor grids, one output per level, ``[B, A*(5+C), H, W]`` or ``[B, A, H, W, 5+C]`` of logits,
  decoded here with the configured anchors (YOLOv5 or YOLOv3/darknet formulas).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from services.detection.onnx_detector import Candidates, OnnxDetector, best_class, xywh_to_xyxy
from services.detection.onnx_model import OnnxModel
from services.detection.preprocess import PreprocessConfig

logger = logging.getLogger(__name__)

Layout = Literal["auto", "yolov5", "yolov8", "yolov8_transposed", "grid"]

ANCHORS_P3_P5: list[list[float]] = [
    [10, 13, 16, 30, 33, 23],
    [30, 61, 62, 45, 59, 119],
    [116, 90, 156, 198, 373, 326],
]
"""The COCO anchors (w, h pairs, input pixels) of YOLOv3 and YOLOv5 at strides 8, 16, 32."""
ANCHORS_TINY: list[list[float]] = [[10, 14, 23, 27, 37, 58], [81, 82, 135, 169, 344, 319]]
"""The COCO anchors of TinyYOLOv3 at strides 16, 32."""
DEFAULT_SCORE_THRESHOLD = 0.25


class YoloConfig(BaseModel):
    """An ONNX YOLO model and how to read it; everything but ``model`` is optional."""

    model_config = ConfigDict(extra="forbid")

    model: Path = Field(title="Path of the .onnx file")
    classes: list[str] | None = Field(default=None, title="Class names by id (default: model metadata 'names')")
    layout: Layout = Field(default="auto", title="Output layout; auto recognises it from the output shapes")
    anchors: list[list[float]] | None = Field(
        default=None, title="Raw-grid anchors per level (w, h pairs in input pixels), smallest stride first"
    )
    grid_formula: Literal["v5", "v3"] = Field(default="v5", title="Raw-grid decoding: YOLOv5 or YOLOv3/darknet")
    score_threshold: float | None = Field(
        default=None, ge=0.0, le=1.0, title="Minimum score (default: metadata score_threshold, else 0.25)"
    )
    nms_iou: float | None = Field(default=None, gt=0.0, le=1.0, title="NMS IoU (default: metadata nms_iou, else 0.45)")
    max_detections: int = Field(default=300, ge=1, title="Most detections per image")
    class_agnostic_nms: bool = Field(default=False, title="Let boxes of different classes suppress each other")
    multi_label: bool = Field(default=False, title="Keep every class above threshold per box, not only the best")
    threads: int | None = Field(default=None, ge=1, title="onnxruntime intra-op threads (default: all cores)")
    preprocess: PreprocessConfig = Field(default_factory=PreprocessConfig, title="Letterbox and normalisation")


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def recognise_layout(outputs: list[np.ndarray], num_classes: int | None) -> tuple[Layout, int]:
    """The layout of a model's outputs and the index of the output to decode (grids: -1, all of them)."""
    for index, out in enumerate(outputs):
        if out.ndim != 3:
            continue
        d1, d2 = out.shape[1], out.shape[2]
        if num_classes is not None:
            if d2 == 5 + num_classes:
                return "yolov5", index
            if d1 == 4 + num_classes:
                return "yolov8", index
            if d2 == 4 + num_classes:
                return "yolov8_transposed", index
            continue
        if d1 >= 5 and d1 < d2:
            return "yolov8", index
        if d2 >= 6 and d2 < d1:
            return "yolov5", index
    if outputs and all(o.ndim in (4, 5) for o in outputs):
        return "grid", -1
    shapes = [o.shape for o in outputs]
    raise ValueError(f"no YOLO layout matches output shapes {shapes} with {num_classes} classes")


def default_anchors(levels: int) -> list[list[float]]:
    """The standard anchors for a model with ``levels`` raw grids."""
    if levels == 3:
        return ANCHORS_P3_P5
    if levels == 2:
        return ANCHORS_TINY
    raise ValueError(f"no default anchors for {levels} grid levels: configure 'anchors'")


def decode_grids(
    grids: list[np.ndarray], anchors: list[list[float]], input_hw: tuple[int, int], formula: str
) -> tuple[np.ndarray, np.ndarray]:
    """(xywh [B, N, 4], class scores [B, N, C]) from raw anchor grids (logits)."""
    order = sorted(range(len(grids)), key=lambda i: -grids[i].shape[2] * grids[i].shape[3])
    if len(anchors) != len(grids):
        raise ValueError(f"{len(grids)} grid outputs but {len(anchors)} anchor levels")
    boxes, scores = [], []
    for level, i in enumerate(order):
        level_anchors = np.asarray(anchors[level], np.float64).reshape(-1, 2)
        na = len(level_anchors)
        raw = grids[i].astype(np.float64)
        if raw.ndim == 4:
            b, ch, h, w = raw.shape
            raw = raw.reshape(b, na, ch // na, h, w).transpose(0, 1, 3, 4, 2)
        b, _, h, w, attrs = raw.shape
        gy, gx = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
        grid = np.stack([gx, gy], axis=-1)[None, None]
        stride = np.array([input_hw[1] / w, input_hw[0] / h])
        anchor_wh = level_anchors[None, :, None, None, :]
        if formula == "v5":
            xy = (_sigmoid(raw[..., :2]) * 2 - 0.5 + grid) * stride
            wh = (_sigmoid(raw[..., 2:4]) * 2) ** 2 * anchor_wh
        else:
            xy = (_sigmoid(raw[..., :2]) + grid) * stride
            wh = np.exp(raw[..., 2:4]) * anchor_wh
        obj = _sigmoid(raw[..., 4:5])
        cls = _sigmoid(raw[..., 5:])
        boxes.append(np.concatenate([xy, wh], axis=-1).reshape(b, -1, 4))
        scores.append((obj * cls).reshape(b, -1, attrs - 5))
    return np.concatenate(boxes, axis=1), np.concatenate(scores, axis=1)


def decode(
    outputs: list[np.ndarray],
    num_classes: int | None,
    layout: Layout,
    input_hw: tuple[int, int],
    anchors: list[list[float]] | None = None,
    grid_formula: str = "v5",
) -> tuple[np.ndarray, np.ndarray, Layout]:
    """(xywh [B, N, 4], class scores [B, N, C], layout used) of a YOLO model's outputs."""
    if layout == "auto":
        layout, index = recognise_layout(outputs, num_classes)
    elif layout == "grid":
        index = -1
    else:
        found = [i for i, o in enumerate(outputs) if o.ndim == 3]
        if not found:
            raise ValueError(f"layout {layout} needs a 3-D output; the model gives {[o.shape for o in outputs]}")
        index = found[0]
    if layout == "grid":
        grids = [o for o in outputs if o.ndim in (4, 5)]
        return (*decode_grids(grids, anchors or default_anchors(len(grids)), input_hw, grid_formula), layout)
    out = outputs[index].astype(np.float64)
    if layout == "yolov8":
        out = out.transpose(0, 2, 1)
    if layout == "yolov5":
        return out[..., :4], out[..., 4:5] * out[..., 5:], layout
    return out[..., :4], out[..., 4:], layout


class YoloDetector(OnnxDetector):
    """A YOLO-family ONNX model run by onnxruntime."""

    def __init__(self, config: YoloConfig, name: str | None = None) -> None:
        model = OnnxModel(config.model, threads=config.threads)
        classes = config.classes or model.names()
        meta = model.metadata
        threshold = config.score_threshold
        if threshold is None:
            threshold = float(meta.get("score_threshold", DEFAULT_SCORE_THRESHOLD))
        nms_iou = config.nms_iou if config.nms_iou is not None else float(meta.get("nms_iou", 0.45))
        super().__init__(
            model,
            name=name or config.model.stem,
            classes=classes or [],
            preprocess=config.preprocess,
            score_threshold=threshold,
            nms_iou=nms_iou,
            max_detections=config.max_detections,
            class_agnostic_nms=config.class_agnostic_nms,
        )
        self.config = config
        self.layout: Layout | None = None

    def candidates(self, outputs: list[np.ndarray], input_hw: tuple[int, int]) -> list[Candidates]:
        """Decode the batch's outputs, then keep each box's best class (or every class, if multi-label)."""
        num_classes = len(self.classes) if self.classes else None
        xywh, scores, layout = decode(
            outputs,
            num_classes,
            self.layout or self.config.layout,
            input_hw,
            self.config.anchors,
            self.config.grid_formula,
        )
        if self.layout is None:
            logger.info("%s: output layout %s, %d classes", self.name, layout, scores.shape[-1])
            self.layout = layout
        if not self.classes:
            self.classes = tuple(str(i) for i in range(scores.shape[-1]))
        boxes = xywh_to_xyxy(xywh)
        return [
            best_class(boxes[i], scores[i], self.score_threshold, self.config.multi_label) for i in range(len(boxes))
        ]
