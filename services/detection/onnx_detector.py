"""What every ONNX detector shares: letterbox, batching, score threshold, class-aware NMS, mapping back."""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from services.detection.detector import RawDetection, check_image
from services.detection.nms import batched_nms
from services.detection.onnx_model import OnnxModel
from services.detection.preprocess import Letterbox, PreprocessConfig, letterbox, to_tensor

logger = logging.getLogger(__name__)

MAX_NMS_INPUT = 3000
"""Most candidates (best scores) of one image that go into NMS."""


@dataclass(frozen=True)
class Candidates:
    """Boxes (x1, y1, x2, y2 in network input pixels), scores and class ids of one image, before NMS."""

    boxes: np.ndarray
    scores: np.ndarray
    class_ids: np.ndarray


def best_class(boxes: np.ndarray, class_scores: np.ndarray, threshold: float, multi_label: bool) -> Candidates:
    """Candidates above ``threshold``: the best class of each box, or every class above it if ``multi_label``."""
    if class_scores.size == 0:
        return Candidates(np.zeros((0, 4)), np.zeros(0), np.zeros(0, np.int64))
    if multi_label:
        rows, cols = np.nonzero(class_scores >= threshold)
        return Candidates(boxes[rows], class_scores[rows, cols], cols.astype(np.int64))
    ids = class_scores.argmax(axis=1)
    scores = class_scores[np.arange(len(ids)), ids]
    keep = scores >= threshold
    return Candidates(boxes[keep], scores[keep], ids[keep].astype(np.int64))


def xywh_to_xyxy(xywh: np.ndarray) -> np.ndarray:
    """(cx, cy, w, h) rows to (x1, y1, x2, y2)."""
    half = xywh[..., 2:4] / 2
    return np.concatenate([xywh[..., :2] - half, xywh[..., :2] + half], axis=-1)


class OnnxDetector(ABC):
    """Base of the ONNX backends; subclasses turn the network's outputs into candidates per image."""

    def __init__(
        self,
        model: OnnxModel,
        *,
        name: str,
        classes: Sequence[str],
        preprocess: PreprocessConfig,
        score_threshold: float,
        nms_iou: float,
        max_detections: int,
        class_agnostic_nms: bool,
    ) -> None:
        self.model = model
        self.name = name
        self.classes = tuple(classes)
        self.preprocess = preprocess
        self.score_threshold = score_threshold
        self.nms_iou = nms_iou
        self.max_detections = max_detections
        self.class_agnostic_nms = class_agnostic_nms
        self.input_size = model.input_size(preprocess.size)

    @abstractmethod
    def candidates(self, outputs: list[np.ndarray], input_hw: tuple[int, int]) -> list[Candidates]:
        """Candidates of each image of a batch whose outputs are ``outputs``."""

    def detect(self, image: np.ndarray) -> list[RawDetection]:
        """Detections in one image."""
        return self.detect_batch([image])[0]

    def detect_batch(self, images: Sequence[np.ndarray]) -> list[list[RawDetection]]:
        """Detections in each image; images of equal input shape run as one batch where the model allows."""
        prepared: list[tuple[np.ndarray, Letterbox]] = []
        for image in images:
            boxed, mapping = letterbox(check_image(image), self.input_size, self.preprocess)
            prepared.append((to_tensor(boxed, self.model.channels, self.preprocess), mapping))
        results: list[list[RawDetection]] = [[] for _ in images]
        groups: dict[tuple[int, ...], list[int]] = {}
        for i, (tensor, _) in enumerate(prepared):
            groups.setdefault(tensor.shape, []).append(i)
        chunk = self.model.fixed_batch or len(images)
        for shape, members in groups.items():
            for start in range(0, len(members), chunk):
                part = members[start : start + chunk]
                batch = np.stack([prepared[i][0] for i in part])
                if self.model.fixed_batch and len(part) < chunk:
                    batch = np.concatenate([batch, np.zeros((chunk - len(part), *shape), np.float32)])
                found = self.candidates(self.model.run(batch), (shape[1], shape[2]))
                for i, cand in zip(part, found, strict=False):
                    results[i] = self._finish(cand, prepared[i][1])
        return results

    def _finish(self, cand: Candidates, mapping: Letterbox) -> list[RawDetection]:
        if len(cand.scores) > MAX_NMS_INPUT:
            top = np.argpartition(-cand.scores, MAX_NMS_INPUT)[:MAX_NMS_INPUT]
            cand = Candidates(cand.boxes[top], cand.scores[top], cand.class_ids[top])
        keep = batched_nms(cand.boxes, cand.scores, cand.class_ids, self.nms_iou, self.class_agnostic_nms)
        keep = keep[: self.max_detections]
        boxes = mapping.to_image(cand.boxes[keep]) if keep.size else np.zeros((0, 4))
        out = []
        for box, score, cls in zip(boxes, cand.scores[keep], cand.class_ids[keep], strict=True):
            if box[2] <= box[0] or box[3] <= box[1]:
                continue
            label = self.classes[cls] if cls < len(self.classes) else str(int(cls))
            x1, y1, x2, y2 = (float(v) for v in box)
            out.append(RawDetection(x1, y1, x2, y2, float(score), int(cls), label))
        return out
