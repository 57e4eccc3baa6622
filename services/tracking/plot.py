"""Success plot (fraction of frames above each IoU threshold) drawn with OpenCV and saved as PNG."""

from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np

logger = logging.getLogger(__name__)

_COLOURS = [
    (180, 119, 31),
    (14, 127, 255),
    (44, 160, 44),
    (40, 39, 214),
    (189, 103, 148),
    (75, 86, 140),
    (194, 119, 227),
    (127, 127, 127),
    (34, 189, 188),
    (207, 190, 23),
    (0, 0, 0),
]
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def success_plot(
    path: Path, thresholds: np.ndarray, curves: dict[str, np.ndarray], title: str = "Success plot"
) -> Path:
    """Draw each tracker's success curve with its AUC in the legend, best first, and write the PNG."""
    width, height, left, right, top, bottom = 720, 540, 70, 190, 40, 60
    canvas = np.full((height, width, 3), 255, dtype=np.uint8)
    pw, ph = width - left - right, height - top - bottom

    def to_px(x: float, y: float) -> tuple[int, int]:
        return (round(left + x * pw), round(top + (1.0 - y) * ph))

    for tick in np.linspace(0, 1, 11):
        cv2.line(canvas, to_px(tick, 0), to_px(tick, 1), (230, 230, 230), 1)
        cv2.line(canvas, to_px(0, tick), to_px(1, tick), (230, 230, 230), 1)
        cv2.putText(canvas, f"{tick:.1f}", (to_px(tick, 0)[0] - 12, height - bottom + 20), _FONT, 0.4, (0, 0, 0))
        cv2.putText(canvas, f"{tick:.1f}", (left - 35, to_px(0, tick)[1] + 4), _FONT, 0.4, (0, 0, 0))
    cv2.rectangle(canvas, to_px(0, 1), to_px(1, 0), (0, 0, 0), 1)
    cv2.putText(canvas, "IoU threshold", (left + pw // 2 - 50, height - 15), _FONT, 0.5, (0, 0, 0))
    cv2.putText(canvas, "Success rate", (5, top - 12), _FONT, 0.5, (0, 0, 0))
    cv2.putText(canvas, title, (left + pw // 2 - 60, top - 12), _FONT, 0.55, (0, 0, 0), 1, cv2.LINE_AA)

    ranked = sorted(curves.items(), key=lambda item: -float(np.mean(item[1])))
    for rank, (name, curve) in enumerate(ranked):
        colour = _COLOURS[rank % len(_COLOURS)]
        points = np.array([to_px(float(x), float(y)) for x, y in zip(thresholds, curve, strict=True)])
        cv2.polylines(canvas, [points.reshape(-1, 1, 2)], False, colour, 2, cv2.LINE_AA)
        y = top + 20 + 22 * rank
        cv2.line(canvas, (width - right + 12, y - 4), (width - right + 36, y - 4), colour, 2)
        label = f"{name} [{float(np.mean(curve)):.3f}]"
        cv2.putText(canvas, label, (width - right + 42, y), _FONT, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), canvas):
        raise OSError(f"could not write {path}")
    logger.info("success plot written to %s", path)
    return path
