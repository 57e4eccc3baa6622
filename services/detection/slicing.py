"""Sliced inference for high-resolution frames: overlapping tiles (and optionally the whole frame, downscaled)
run through any detector in one batch, boxes mapped back and merged with care at the tile seams.

Merging, per frame:

1. a box within ``edge_margin`` px of an *inner* tile edge (one that is not the frame's border) is *cut*: the
   object may go on in the next tile;
2. a cut box is dropped when a box of the same class that is not cut covers a fifth of it or more and comes
   from a tile (or the full-frame pass) whose window holds the cut box: that tile saw the object whole;
3. cut boxes left over (objects larger than the overlap, seen whole by no tile) are joined across tiles when
   they overlap and agree along one axis, into the union of their boxes: one object, not two halves;
4. class-aware NMS over what is left removes objects seen whole by two tiles.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from services.detection.detector import Detector, RawDetection, check_image
from services.detection.nms import batched_nms

logger = logging.getLogger(__name__)

COVER = 0.2
"""Share of a cut box that a whole box of its class must cover for the cut one to be dropped."""
AGREE = 0.6
"""1-D IoU along one axis above which two overlapping cut boxes are one object cut by a seam."""


class SlicingConfig(BaseModel):
    """How a camera's frames are cut into tiles (``slicing`` in the camera's detection settings)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    tile: tuple[int, int] = Field(
        default=(720, 1280), title="Tile size (height, width) in frame pixels; each tile is letterboxed to the input"
    )
    overlap: int = Field(
        default=128, ge=0, title="Least overlap of neighbouring tiles (px): objects up to this size lie whole in one"
    )
    full_frame: bool = Field(default=True, title="Add a pass over the whole frame, downscaled (large objects)")
    edge_margin: float = Field(default=2.0, ge=0, title="A box this close (px) to an inner tile edge counts as cut")
    nms_iou: float = Field(default=0.5, gt=0.0, le=1.0, title="IoU of the NMS that merges the tiles' boxes")
    batch: int = Field(
        default=32, ge=1, le=256, title="Most tiles per detector call (one ONNX batch; bounds the memory it takes)"
    )

    @model_validator(mode="after")
    def _overlap_fits(self) -> SlicingConfig:
        if min(self.tile) < 32:
            raise ValueError("slicing tile sides must be at least 32 px")
        if self.overlap >= min(self.tile):
            raise ValueError(f"slicing overlap {self.overlap} must be smaller than the tile's sides {self.tile}")
        return self

    @classmethod
    def parse(cls, text: str) -> SlicingConfig:
        """From ``WxH:OVERLAP`` or ``WxH:OVERLAP:nofull`` (e.g. ``1280x720:128``); ``W`` alone is a square."""
        parts = text.strip().split(":")
        if not 1 <= len(parts) <= 3 or (len(parts) == 3 and parts[2] not in ("full", "nofull")):
            raise ValueError(f"slicing {text!r}: expected WxH:OVERLAP[:nofull], e.g. 1280x720:128")
        try:
            sides = [int(v) for v in parts[0].lower().split("x")]
            overlap = int(parts[1]) if len(parts) > 1 else 128
        except ValueError as exc:
            raise ValueError(f"slicing {text!r}: expected WxH:OVERLAP[:nofull], e.g. 1280x720:128") from exc
        if len(sides) not in (1, 2):
            raise ValueError(f"slicing {text!r}: the tile is W or WxH")
        width, height = (sides[0], sides[0]) if len(sides) == 1 else sides
        return cls(tile=(height, width), overlap=overlap, full_frame=len(parts) < 3 or parts[2] == "full")


@dataclass(frozen=True, slots=True)
class Tile:
    """A tile's pixel window in the frame (x1, y1 exclusive) and which of its edges are inner (not the border)."""

    x0: int
    y0: int
    x1: int
    y1: int
    frame_w: int
    frame_h: int

    def cut(self, det: RawDetection, margin: float) -> bool:
        """Whether ``det`` (tile pixels) reaches an inner edge of this tile."""
        return (
            (self.x0 > 0 and det.x1 <= margin)
            or (self.y0 > 0 and det.y1 <= margin)
            or (self.x1 < self.frame_w and det.x2 >= self.x1 - self.x0 - margin)
            or (self.y1 < self.frame_h and det.y2 >= self.y1 - self.y0 - margin)
        )


def _starts(size: int, tile: int, overlap: int) -> tuple[list[int], int]:
    """Evenly spread tile origins along one axis covering ``size`` with at least ``overlap``, and the tile length."""
    if size <= tile:
        return [0], size
    count = math.ceil((size - overlap) / (tile - overlap))
    return [round(i * (size - tile) / (count - 1)) for i in range(count)], tile


def tile_grid(width: int, height: int, config: SlicingConfig) -> list[Tile]:
    """The tiles of a ``width`` x ``height`` frame, row by row; a frame that fits one tile is one tile."""
    xs, tile_w = _starts(width, config.tile[1], config.overlap)
    ys, tile_h = _starts(height, config.tile[0], config.overlap)
    return [Tile(x, y, x + tile_w, y + tile_h, width, height) for y in ys for x in xs]


@dataclass(frozen=True, slots=True)
class Piece:
    """A detection in frame pixels, from which tile (-1: the full frame) and its window (x0, y0, x1, y1), and
    whether a seam cut it."""

    det: RawDetection
    tile: int
    cut: bool
    window: tuple[float, float, float, float] = (-math.inf, -math.inf, math.inf, math.inf)

    def holds(self, other: RawDetection) -> bool:
        """Whether ``other`` lies inside this piece's window."""
        x0, y0, x1, y1 = self.window
        return x0 <= other.x1 and y0 <= other.y1 and other.x2 <= x1 and other.y2 <= y1


def _boxes(pieces: Sequence[Piece]) -> np.ndarray:
    return np.array([[p.det.x1, p.det.y1, p.det.x2, p.det.y2] for p in pieces], np.float64).reshape(-1, 4)


def _overlap_1d(a0: float, a1: float, b0: float, b1: float) -> tuple[float, float]:
    """(intersection, IoU) of two intervals."""
    inter = max(0.0, min(a1, b1) - max(a0, b0))
    union = (a1 - a0) + (b1 - b0) - inter
    return inter, inter / union if union > 0 else 0.0


def _same_object(a: RawDetection, b: RawDetection) -> bool:
    """Two cut boxes of one object: they overlap, and agree along one axis."""
    ix, iou_x = _overlap_1d(a.x1, a.x2, b.x1, b.x2)
    iy, iou_y = _overlap_1d(a.y1, a.y2, b.y1, b.y2)
    return ix > 0 and iy > 0 and max(iou_x, iou_y) >= AGREE


def _join(group: Sequence[RawDetection]) -> RawDetection:
    """The union box of one object's cut pieces, with the best piece's score and class."""
    best = max(group, key=lambda d: d.score)
    return RawDetection(
        min(d.x1 for d in group),
        min(d.y1 for d in group),
        max(d.x2 for d in group),
        max(d.y2 for d in group),
        best.score,
        best.class_id,
        best.label,
    )


def merge(pieces: Sequence[Piece], nms_iou: float) -> list[RawDetection]:
    """One frame's detections from its tiles' pieces (see the module's docstring), best score first."""
    whole = [p for p in pieces if not p.cut]
    cut = [p for p in pieces if p.cut]
    whole_boxes = _boxes(whole)
    whole_ids = np.array([p.det.class_id for p in whole], np.int64)
    remaining: list[Piece] = []
    for piece in cut:
        d = piece.det
        same = (whole_ids == d.class_id) & np.array([w.holds(d) for w in whole], bool)
        if same.any():
            b = whole_boxes[same]
            inter = np.clip(np.minimum(b[:, 2], d.x2) - np.maximum(b[:, 0], d.x1), 0, None) * np.clip(
                np.minimum(b[:, 3], d.y2) - np.maximum(b[:, 1], d.y1), 0, None
            )
            area = max((d.x2 - d.x1) * (d.y2 - d.y1), 1e-9)
            if float(inter.max()) / area >= COVER:
                continue
        remaining.append(piece)
    parent = list(range(len(remaining)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, a in enumerate(remaining):
        for j in range(i + 1, len(remaining)):
            b = remaining[j]
            if a.tile != b.tile and a.det.class_id == b.det.class_id and _same_object(a.det, b.det):
                parent[root(j)] = root(i)
    groups: dict[int, list[RawDetection]] = {}
    for i, piece in enumerate(remaining):
        groups.setdefault(root(i), []).append(piece.det)
    survivors = [p.det for p in whole] + [_join(g) for g in groups.values()]
    if not survivors:
        return []
    boxes = np.array([[d.x1, d.y1, d.x2, d.y2] for d in survivors], np.float64)
    scores = np.array([d.score for d in survivors], np.float64)
    ids = np.array([d.class_id for d in survivors], np.int64)
    return [survivors[i] for i in batched_nms(boxes, scores, ids, nms_iou)]


def _shift(det: RawDetection, dx: int, dy: int) -> RawDetection:
    return RawDetection(det.x1 + dx, det.y1 + dy, det.x2 + dx, det.y2 + dy, det.score, det.class_id, det.label)


class SlicedDetector:
    """Runs ``inner`` over each frame's tiles (and the frame itself, if ``full_frame``) as one batch, and
    merges; a frame that fits in one tile is detected as it is."""

    def __init__(self, inner: Detector, config: SlicingConfig) -> None:
        self.inner = inner
        self.config = config
        self.name = inner.name
        self.classes = inner.classes

    @property
    def score_threshold(self) -> float:
        """The inner detector's operating point (evaluation lowers and restores it)."""
        return self.inner.score_threshold

    @score_threshold.setter
    def score_threshold(self, value: float) -> None:
        self.inner.score_threshold = value

    def tiles(self, image: np.ndarray) -> list[Tile]:
        """The tiles of ``image``."""
        height, width = image.shape[:2]
        return tile_grid(width, height, self.config)

    def detect(self, image: np.ndarray) -> list[RawDetection]:
        """Detections in one frame."""
        return self.detect_batch([image])[0]

    def detect_batch(self, images: Sequence[np.ndarray]) -> list[list[RawDetection]]:
        """Detections in each frame; the tiles of all the frames go to the inner detector together, ``batch`` at
        a time (one ONNX run each where the model's batch is dynamic)."""
        crops: list[np.ndarray] = []
        plan: list[tuple[int, Tile | None]] = []
        sliced: set[int] = set()
        for index, given in enumerate(images):
            image = check_image(given)
            tiles = self.tiles(image)
            if len(tiles) == 1:
                crops.append(image)
                plan.append((index, None))
                continue
            sliced.add(index)
            for tile in tiles:
                crops.append(image[tile.y0 : tile.y1, tile.x0 : tile.x1])
                plan.append((index, tile))
            if self.config.full_frame:
                crops.append(image)
                plan.append((index, None))
        found: list[list[RawDetection]] = []
        for start in range(0, len(crops), self.config.batch):
            found.extend(self.inner.detect_batch(crops[start : start + self.config.batch]))
        self.classes = self.inner.classes
        pieces: list[list[Piece]] = [[] for _ in images]
        for number, ((index, source), dets) in enumerate(zip(plan, found, strict=True)):
            for det in dets:
                if source is None:
                    pieces[index].append(Piece(det, -1, False))
                else:
                    cut = source.cut(det, self.config.edge_margin)
                    window = (source.x0, source.y0, source.x1, source.y1)
                    pieces[index].append(Piece(_shift(det, source.x0, source.y0), number, cut, window))
        return [
            merge(p, self.config.nms_iou) if i in sliced else [piece.det for piece in p] for i, p in enumerate(pieces)
        ]
