"""PNG charts of the evaluation drawn with OpenCV (bar charts, line charts, a bird's-eye scene)."""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

logger = logging.getLogger(__name__)

WIDTH, HEIGHT = 900, 480
LEFT, RIGHT, TOP, BOTTOM = 70, 20, 50, 110
PALETTE = ((200, 90, 30), (40, 150, 40), (30, 30, 200), (150, 60, 150), (20, 160, 200), (100, 100, 100))
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def _canvas(title: str) -> NDArray[np.uint8]:
    img = np.full((HEIGHT, WIDTH, 3), 255, dtype=np.uint8)
    cv2.putText(img, title, (LEFT, 30), _FONT, 0.65, (0, 0, 0), 1, cv2.LINE_AA)
    return img


def _axes(img: NDArray[np.uint8], top: float) -> None:
    x0, y0, y1 = LEFT, HEIGHT - BOTTOM, TOP
    cv2.line(img, (x0, y0), (WIDTH - RIGHT, y0), (0, 0, 0), 1)
    cv2.line(img, (x0, y0), (x0, y1), (0, 0, 0), 1)
    for k in range(6):
        value = top * k / 5
        y = int(y0 - (y0 - y1) * k / 5)
        cv2.line(img, (x0 - 4, y), (WIDTH - RIGHT, y), (225, 225, 225), 1)
        cv2.putText(img, f"{value:.2f}", (8, y + 4), _FONT, 0.4, (0, 0, 0), 1, cv2.LINE_AA)


def _legend(img: NDArray[np.uint8], names: Sequence[str]) -> None:
    x = LEFT
    for k, name in enumerate(names):
        cv2.rectangle(img, (x, HEIGHT - 22), (x + 12, HEIGHT - 10), PALETTE[k % len(PALETTE)], -1)
        cv2.putText(img, name, (x + 16, HEIGHT - 11), _FONT, 0.42, (0, 0, 0), 1, cv2.LINE_AA)
        x += 22 + 9 * len(name)


def _y(value: float, top: float) -> int:
    y0, y1 = HEIGHT - BOTTOM, TOP
    return int(y0 - (y0 - y1) * min(max(value, 0.0), top) / top)


def bar_chart(path: Path, title: str, categories: Sequence[str], series: dict[str, Sequence[float | None]]) -> None:
    """Grouped bars: one group per category, one bar per series (None: no bar)."""
    img = _canvas(title)
    values = [v for vs in series.values() for v in vs if v is not None and not math.isnan(v)]
    top = max(values, default=1.0) * 1.15 or 1.0
    _axes(img, top)
    group = (WIDTH - LEFT - RIGHT) / max(len(categories), 1)
    bar = group * 0.8 / max(len(series), 1)
    for c, name in enumerate(categories):
        gx = LEFT + c * group + group * 0.1
        for s, vs in enumerate(series.values()):
            v = vs[c]
            if v is None or math.isnan(v):
                continue
            x = int(gx + s * bar)
            cv2.rectangle(img, (x, _y(v, top)), (int(x + bar - 2), HEIGHT - BOTTOM), PALETTE[s % len(PALETTE)], -1)
            cv2.putText(img, f"{v:.3f}", (x, _y(v, top) - 4), _FONT, 0.33, (0, 0, 0), 1, cv2.LINE_AA)
        _label(img, name, int(gx), HEIGHT - BOTTOM + 16)
    _legend(img, list(series))
    _write(path, img)


def line_chart(
    path: Path, title: str, xs: Sequence[str], series: dict[str, Sequence[float | None]], top: float = 1.0
) -> None:
    """Lines over categorical x values (None: gap)."""
    img = _canvas(title)
    _axes(img, top)
    step = (WIDTH - LEFT - RIGHT) / max(len(xs), 1)
    for k, name in enumerate(xs):
        _label(img, name, int(LEFT + step * (k + 0.3)), HEIGHT - BOTTOM + 16)
    for s, vs in enumerate(series.values()):
        pts = [
            (int(LEFT + step * (k + 0.5)), _y(v, top)) for k, v in enumerate(vs) if v is not None and not math.isnan(v)
        ]
        color = PALETTE[s % len(PALETTE)]
        for a, b in itertools.pairwise(pts):
            cv2.line(img, a, b, color, 2, cv2.LINE_AA)
        for p in pts:
            cv2.circle(img, p, 4, color, -1, cv2.LINE_AA)
    _legend(img, list(series))
    _write(path, img)


def scene_chart(
    path: Path,
    title: str,
    points: NDArray[np.float64],
    truth: Sequence[NDArray[np.float64]],
    detections: Sequence[NDArray[np.float64]],
    usvs: Sequence[NDArray[np.float64]],
    extent_m: float = 130.0,
) -> None:
    """Bird's-eye view: fused points (grey), ground-truth boxes (green), detections (red), USVs (blue)."""
    size = 800
    img = np.full((size, size, 3), 255, dtype=np.uint8)
    centre = np.mean([u[:2] for u in usvs], axis=0) if usvs else np.zeros(2)

    def px(xy: NDArray[np.float64]) -> NDArray[np.int32]:
        rel = (np.asarray(xy)[..., :2] - centre) / (2 * extent_m) * size
        return np.stack([size / 2 + rel[..., 0], size / 2 - rel[..., 1]], axis=-1).astype(np.int32)

    for p in px(points):
        if 0 <= p[0] < size and 0 <= p[1] < size:
            img[p[1], p[0]] = (150, 150, 150)
    for corners in truth:
        cv2.polylines(img, [px(corners)], True, (40, 160, 40), 2, cv2.LINE_AA)
    for corners in detections:
        cv2.polylines(img, [px(corners)], True, (30, 30, 220), 1, cv2.LINE_AA)
    for u in usvs:
        cv2.circle(img, tuple(int(v) for v in px(u)), 5, (200, 90, 30), -1, cv2.LINE_AA)
    cv2.putText(img, title, (10, 24), _FONT, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(
        img,
        f"{2 * extent_m:.0f} m across; green truth, red detections, blue USVs",
        (10, size - 12),
        _FONT,
        0.45,
        (0, 0, 0),
        1,
        cv2.LINE_AA,
    )
    _write(path, img)


def _label(img: NDArray[np.uint8], text: str, x: int, y: int) -> None:
    for k, part in enumerate(text.split("_")[:3]):
        cv2.putText(img, part, (x, y + 14 * k), _FONT, 0.38, (0, 0, 0), 1, cv2.LINE_AA)


def _write(path: Path, img: NDArray[np.uint8]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), img):
        raise OSError(f"cannot write {path}")
