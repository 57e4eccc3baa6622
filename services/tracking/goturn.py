"""GOTURN (Held et al. 2016) on a user-supplied ONNX network, run by onnxruntime.

OpenCV 5 has no GOTURN tracker and no Caffe importer, so the platform runs the network itself. The ONNX file
(for example the published ``goturn.caffemodel`` converted to ONNX) takes two 1x3x227x227 float BGR crops with
the CaffeNet mean removed, the previous frame's target first and the current frame's search region second,
both covering the previous box grown by ``CONTEXT`` around its centre; it returns the new box as
(x1, y1, x2, y2) in units of a tenth of the crop.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import cv2
import numpy as np
import onnxruntime as ort

from services.tracking.boxes import Box, center
from shared.inference import session_options

logger = logging.getLogger(__name__)

INPUT_SIZE = 227
CONTEXT = 2.0
OUTPUT_SCALE = 10.0
MEAN_BGR = (104.0, 117.0, 123.0)


class GoturnModelError(ValueError):
    """The ONNX file does not have GOTURN's two inputs and one box output."""


class GoturnTracker:
    """Regresses the box in the current frame from crops of the previous and current frames."""

    def __init__(self, model_path: Path) -> None:
        options = session_options()
        options.log_severity_level = 3
        try:
            self._session = ort.InferenceSession(str(model_path), options, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime's own exception types share no base but Exception
            raise GoturnModelError(f"onnxruntime could not load {model_path}: {exc}") from exc
        inputs = self._session.get_inputs()
        if len(inputs) != 2:
            raise GoturnModelError(f"{model_path} has {len(inputs)} inputs; GOTURN takes 2 (target, search)")
        self._inputs = (inputs[0].name, inputs[1].name)
        self._prev: np.ndarray | None = None
        self._box: Box = (0.0, 0.0, 0.0, 0.0)

    def init(self, frame: np.ndarray, box: Box) -> None:
        """Remember the first frame and the target's box in it."""
        self._prev = frame
        self._box = box

    def update(self, frame: np.ndarray) -> tuple[bool, Box, float | None]:
        """Find the target in ``frame``; GOTURN gives no confidence."""
        if self._prev is None:
            raise RuntimeError("GoturnTracker.update called before init")
        cx, cy = center(self._box)
        cw, ch = self._box[2] * CONTEXT, self._box[3] * CONTEXT
        rx, ry = cx - cw / 2.0, cy - ch / 2.0
        feeds = {
            self._inputs[0]: _blob(self._prev, rx, ry, cw, ch),
            self._inputs[1]: _blob(frame, rx, ry, cw, ch),
        }
        out = np.asarray(self._session.run(None, feeds)[0], dtype=np.float64).reshape(-1)
        if out.size < 4:
            raise GoturnModelError(f"GOTURN output has {out.size} values, expected 4")
        x1, y1, x2, y2 = (out[:4] / OUTPUT_SCALE) * np.array([cw, ch, cw, ch]) + np.array([rx, ry, rx, ry])
        box: Box = (float(x1), float(y1), float(x2 - x1), float(y2 - y1))
        ok = all(math.isfinite(v) for v in box) and box[2] > 0 and box[3] > 0
        if ok:
            self._box = box
            self._prev = frame
        return ok, box, None


def _blob(frame: np.ndarray, rx: float, ry: float, cw: float, ch: float) -> np.ndarray:
    """Crop the region (padding with the mean outside the frame), resize to the input size, remove the mean."""
    sx, sy = INPUT_SIZE / cw, INPUT_SIZE / ch
    warp = np.array([[sx, 0.0, -rx * sx], [0.0, sy, -ry * sy]])
    image = frame if frame.ndim == 3 else cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    crop = cv2.warpAffine(image, warp, (INPUT_SIZE, INPUT_SIZE), flags=cv2.INTER_LINEAR, borderValue=MEAN_BGR).astype(
        np.float32
    )
    crop -= np.array(MEAN_BGR, dtype=np.float32)
    return np.ascontiguousarray(crop.transpose(2, 0, 1)[None])
