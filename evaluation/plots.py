"""PNG charts of the evaluations, drawn with matplotlib's Agg backend (no display needed)."""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # before pyplot: files only, never a window

import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import ArrayLike, NDArray

logger = logging.getLogger(__name__)

Series = Mapping[str, Sequence[float | None]]


@contextmanager
def figure(path: Path, title: str, size: tuple[float, float] = (8.0, 5.0)) -> Iterator[Any]:
    """Axes to draw on; the figure is written to ``path`` (PNG, folders made) when the block ends."""
    fig, axes = plt.subplots(figsize=size, dpi=100)
    try:
        axes.set_title(title)
        yield axes
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, bbox_inches="tight")
    finally:
        plt.close(fig)
    logger.info("chart written to %s", path)


def curves(
    path: Path,
    title: str,
    series: Mapping[str, tuple[ArrayLike, ArrayLike]],
    *,
    xlabel: str,
    ylabel: str,
    legend: str = "best",
) -> Path:
    """One line per named (x, y) curve on the unit square (precision-recall, success rates)."""
    with figure(path, title, size=(6.4, 6.4)) as axes:
        for name, (x, y) in series.items():
            axes.plot(x, y, label=name, linewidth=2)
        axes.set(xlim=(0, 1), ylim=(0, 1.02), xlabel=xlabel, ylabel=ylabel)
        axes.grid(True, alpha=0.3)
        if series:
            axes.legend(loc=legend)
    return path


def _values(values: Sequence[float | None]) -> list[float]:
    return [math.nan if v is None else float(v) for v in values]


def bars(path: Path, title: str, categories: Sequence[str], series: Series) -> Path:
    """Grouped bars, one group per category and one bar per series, labelled with their values (None: no bar)."""
    with figure(path, title, size=(9.0, 4.8)) as axes:
        width = 0.8 / max(len(series), 1)
        x = np.arange(len(categories))
        for k, (name, values) in enumerate(series.items()):
            drawn = axes.bar(x + (k - (len(series) - 1) / 2) * width, _values(values), width, label=name)
            axes.bar_label(drawn, fmt="%.3f", fontsize=7)
        axes.set_xticks(x, list(categories), rotation=20, ha="right")
        axes.grid(True, axis="y", alpha=0.3)
        axes.legend()
    return path


def category_lines(path: Path, title: str, xs: Sequence[str], series: Series, top: float = 1.0) -> Path:
    """Lines with markers over categorical x values, from 0 to ``top`` (None: a gap)."""
    with figure(path, title, size=(9.0, 4.8)) as axes:
        for name, values in series.items():
            axes.plot(list(xs), _values(values), marker="o", label=name)
        axes.set_ylim(0, top)
        axes.grid(True, alpha=0.3)
        axes.legend()
    return path


def scene(
    path: Path,
    title: str,
    points: NDArray[np.float64],
    truth: Sequence[NDArray[np.float64]],
    detections: Sequence[NDArray[np.float64]],
    usvs: Sequence[NDArray[np.float64]],
    extent_m: float = 130.0,
) -> Path:
    """Bird's-eye view (m): points (grey), ground-truth boxes (green), detections (red), USVs (blue)."""
    centre = np.mean([u[:2] for u in usvs], axis=0) if usvs else np.zeros(2)
    with figure(path, title, size=(8.0, 8.0)) as axes:
        if len(points):
            axes.scatter(points[:, 0], points[:, 1], s=0.5, c="0.6", linewidths=0)
        for k, corners in enumerate(truth):
            ring = np.vstack([corners[:, :2], corners[:1, :2]])
            axes.plot(ring[:, 0], ring[:, 1], color="tab:green", linewidth=2, label="truth" if k == 0 else None)
        for k, corners in enumerate(detections):
            ring = np.vstack([corners[:, :2], corners[:1, :2]])
            axes.plot(ring[:, 0], ring[:, 1], color="tab:red", linewidth=1, label="detection" if k == 0 else None)
        for k, u in enumerate(usvs):
            axes.plot(u[0], u[1], "o", color="tab:blue", markersize=7, label="USV" if k == 0 else None)
        axes.set(
            xlim=(centre[0] - extent_m, centre[0] + extent_m),
            ylim=(centre[1] - extent_m, centre[1] + extent_m),
            xlabel="east (m)",
            ylabel="north (m)",
            aspect="equal",
        )
        if truth or detections or usvs:
            axes.legend(loc="upper right")
    return path
