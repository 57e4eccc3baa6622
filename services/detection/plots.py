"""Precision-recall plot as a PNG: matplotlib when installed, else drawn with OpenCV."""

from __future__ import annotations

import importlib.util
import logging
from collections.abc import Mapping
from pathlib import Path

import cv2
import numpy as np

logger = logging.getLogger(__name__)

COLOURS_BGR = [(180, 119, 31), (14, 127, 255), (44, 160, 44), (40, 39, 214), (189, 103, 148), (75, 86, 140)]
SIZE = 640
MARGIN = 60


def _legend(name: str, ap: float | None) -> str:
    return f"{name} AP50={ap:.3f}" if ap is not None else name


def save_pr_plot(
    curves: Mapping[str, tuple[np.ndarray, np.ndarray]],
    ap: Mapping[str, float | None],
    path: Path,
    title: str,
    use_matplotlib: bool | None = None,
) -> Path:
    """Write precision against recall of each class to ``path`` (PNG); ``use_matplotlib`` None: if installed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if use_matplotlib is None:
        use_matplotlib = importlib.util.find_spec("matplotlib") is not None
    if use_matplotlib:
        _matplotlib_plot(curves, ap, path, title)
    else:
        _opencv_plot(curves, ap, path, title)
    logger.info("precision-recall plot written to %s", path)
    return path


def _matplotlib_plot(
    curves: Mapping[str, tuple[np.ndarray, np.ndarray]], ap: Mapping[str, float | None], path: Path, title: str
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(figsize=(6.4, 6.4), dpi=100)
    for name, (recall, precision) in curves.items():
        axes.plot(recall, precision, label=_legend(name, ap.get(name)))
    axes.set(xlim=(0, 1), ylim=(0, 1.02), xlabel="recall", ylabel="precision", title=title)
    axes.grid(True, alpha=0.3)
    axes.legend(loc="lower left")
    fig.savefig(path)
    plt.close(fig)


def _opencv_plot(
    curves: Mapping[str, tuple[np.ndarray, np.ndarray]], ap: Mapping[str, float | None], path: Path, title: str
) -> None:
    canvas = np.full((SIZE, SIZE, 3), 255, np.uint8)
    span = SIZE - 2 * MARGIN

    def point(r: float, p: float) -> tuple[int, int]:
        return MARGIN + round(r * span), SIZE - MARGIN - round(p * span)

    for tick in np.linspace(0, 1, 6):
        cv2.line(canvas, point(tick, 0), point(tick, 1), (230, 230, 230), 1)
        cv2.line(canvas, point(0, tick), point(1, tick), (230, 230, 230), 1)
        cv2.putText(
            canvas,
            f"{tick:.1f}",
            (point(tick, 0)[0] - 12, SIZE - MARGIN + 20),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.4,
            (0, 0, 0),
            1,
        )
        cv2.putText(
            canvas, f"{tick:.1f}", (MARGIN - 35, point(0, tick)[1] + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1
        )
    cv2.rectangle(canvas, point(0, 1), point(1, 0), (0, 0, 0), 1)
    legend_top = SIZE - MARGIN - 12 - 20 * len(curves)
    if curves:
        cv2.rectangle(canvas, (MARGIN + 4, legend_top), (MARGIN + 230, SIZE - MARGIN - 4), (255, 255, 255), -1)
    for i, (recall, precision) in enumerate(curves.values()):
        colour = COLOURS_BGR[i % len(COLOURS_BGR)]
        pts = np.array([point(float(r), float(p)) for r, p in zip(recall, precision, strict=True)], np.int32)
        if len(pts):
            cv2.polylines(canvas, [pts.reshape(-1, 1, 2)], False, colour, 2, cv2.LINE_AA)
    for i, name in enumerate(curves):
        colour = COLOURS_BGR[i % len(COLOURS_BGR)]
        at = (MARGIN + 10, legend_top + 16 + 20 * i)
        cv2.putText(canvas, _legend(name, ap.get(name)), at, cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 1, cv2.LINE_AA)
    cv2.putText(canvas, title, (MARGIN, MARGIN - 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(canvas, "recall", (SIZE // 2 - 25, SIZE - 15), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(canvas, "precision", (5, MARGIN - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    if not cv2.imwrite(str(path), canvas):
        raise OSError(f"cannot write {path}")
