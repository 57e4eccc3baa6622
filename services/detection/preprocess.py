"""Letterbox resizing to a network's input and the mapping of boxes back to the original image."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from services.detection.detector import to_bgr, to_grey

logger = logging.getLogger(__name__)


class PreprocessConfig(BaseModel):
    """How an image becomes a network input tensor."""

    model_config = ConfigDict(extra="forbid")

    size: tuple[int, int] | None = Field(
        default=None, title="Input size (height, width); None: the model's fixed input or its metadata imgsz"
    )
    keep_ratio: bool = Field(default=True, title="Letterbox (keep aspect ratio, pad); False: plain resize")
    stride_pad: bool = Field(
        default=False,
        title="Pad only up to a multiple of stride (inputs of varying size; needs a model with dynamic H, W)",
    )
    stride: int = Field(default=32, ge=1, title="Stride the padded size is a multiple of")
    scale_up: bool = Field(default=True, title="Allow enlarging images smaller than the input")
    centre: bool = Field(default=True, title="Centre the image in the padding (else pad right and bottom)")
    pad_value: int = Field(default=114, ge=0, le=255, title="Grey level of the padding")
    rgb: bool = Field(default=True, title="Feed channels in RGB order (else BGR)")
    scale: float = Field(default=1 / 255, gt=0, title="Factor applied to pixel values before mean/std")
    mean: tuple[float, float, float] = Field(default=(0.0, 0.0, 0.0), title="Per-channel mean subtracted (after scale)")
    std: tuple[float, float, float] = Field(default=(1.0, 1.0, 1.0), title="Per-channel std divided (after mean)")


@dataclass(frozen=True)
class Letterbox:
    """Where the original image lies in the network input: x_in = x * scale_x + pad_x (same for y)."""

    scale_x: float
    scale_y: float
    pad_x: float
    pad_y: float
    width: int
    height: int

    def to_image(self, boxes: np.ndarray) -> np.ndarray:
        """Map (x1, y1, x2, y2) boxes from input pixels back to the original image, clipped to it."""
        out = np.empty_like(boxes, dtype=np.float64)
        out[:, [0, 2]] = (boxes[:, [0, 2]] - self.pad_x) / self.scale_x
        out[:, [1, 3]] = (boxes[:, [1, 3]] - self.pad_y) / self.scale_y
        out[:, [0, 2]] = out[:, [0, 2]].clip(0, self.width)
        out[:, [1, 3]] = out[:, [1, 3]].clip(0, self.height)
        return out

    def to_input(self, boxes: np.ndarray) -> np.ndarray:
        """Map (x1, y1, x2, y2) boxes from the original image to input pixels."""
        out = np.empty_like(boxes, dtype=np.float64)
        out[:, [0, 2]] = boxes[:, [0, 2]] * self.scale_x + self.pad_x
        out[:, [1, 3]] = boxes[:, [1, 3]] * self.scale_y + self.pad_y
        return out


def letterbox(image: np.ndarray, size: tuple[int, int], config: PreprocessConfig) -> tuple[np.ndarray, Letterbox]:
    """Resize ``image`` into ``size`` (height, width) as ``config`` says; returns the padded image and the mapping."""
    height, width = image.shape[:2]
    target_h, target_w = size
    if not config.keep_ratio:
        resized = cv2.resize(image, (target_w, target_h), interpolation=cv2.INTER_LINEAR)
        return resized, Letterbox(target_w / width, target_h / height, 0.0, 0.0, width, height)
    ratio = min(target_h / height, target_w / width)
    if not config.scale_up:
        ratio = min(ratio, 1.0)
    new_w, new_h = max(1, round(width * ratio)), max(1, round(height * ratio))
    if config.stride_pad:
        target_w = math.ceil(new_w / config.stride) * config.stride
        target_h = math.ceil(new_h / config.stride) * config.stride
    resized = (
        image
        if (new_w, new_h) == (width, height)
        else cv2.resize(image, (new_w, new_h), interpolation=cv2.INTER_LINEAR)
    )
    dw, dh = target_w - new_w, target_h - new_h
    left, top = (dw // 2, dh // 2) if config.centre else (0, 0)
    value: tuple[int, ...] = (config.pad_value,) * (3 if resized.ndim == 3 else 1)
    padded = cv2.copyMakeBorder(resized, top, dh - top, left, dw - left, cv2.BORDER_CONSTANT, value=value)
    return padded, Letterbox(new_w / width, new_h / height, float(left), float(top), width, height)


def to_tensor(image: np.ndarray, channels: int, config: PreprocessConfig) -> np.ndarray:
    """CHW float32 tensor of a letterboxed image for a network with ``channels`` input channels (1 or 3).

    ``cv2.dnn.blobFromImage`` does the channel swap, scaling, mean and the HWC-to-CHW copy in one pass (about
    ten times faster than the same steps in numpy on a 960 x 544 frame); a per-channel std is divided after.
    """
    used = 1 if channels == 1 else 3
    mean: tuple[float, ...] = config.mean[:used]
    std: tuple[float, ...] = config.std[:used]
    pixels, swap = (to_grey(image), False) if channels == 1 else (to_bgr(image), config.rgb)
    blob = cv2.dnn.blobFromImage(
        pixels, scalefactor=config.scale, mean=tuple(m / config.scale for m in mean), swapRB=swap, crop=False
    )[0]
    if any(d != 1.0 for d in std):
        blob /= np.asarray(std, np.float32)[:, None, None]
    return blob
