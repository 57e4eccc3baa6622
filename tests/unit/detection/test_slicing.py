"""Sliced inference: tiles, seams and merging, on a real small ONNX detector built here."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import pytest

from services.detection.detector import Detector, RawDetection
from services.detection.slicing import Piece, SlicedDetector, SlicingConfig, Tile, merge, tile_grid
from services.detection.yolo import YoloConfig, YoloDetector
from tests.unit.detection.detection_onnx_builders import bright_spot_model

WIDTH, HEIGHT = 3840, 2160
TILES = SlicingConfig(tile=(640, 640), overlap=64, full_frame=True)


class Batches:
    """A detector that records how many images each ``detect_batch`` call got."""

    def __init__(self, inner: Detector) -> None:
        self.inner, self.calls = inner, list[int]()
        self.name, self.classes, self.score_threshold = inner.name, inner.classes, inner.score_threshold

    def detect(self, image: np.ndarray) -> list[RawDetection]:
        return self.detect_batch([image])[0]

    def detect_batch(self, images: Sequence[np.ndarray]) -> list[list[RawDetection]]:
        self.calls.append(len(images))
        return self.inner.detect_batch(images)


@pytest.fixture(scope="module")
def spots(tmp_path_factory: pytest.TempPathFactory) -> YoloDetector:
    path = bright_spot_model(tmp_path_factory.mktemp("spots") / "spots.onnx")
    return YoloDetector(YoloConfig(model=path))


def frame(*squares: tuple[int, int, int]) -> np.ndarray:
    """A dark 4K frame with bright squares (x, y, side)."""
    image = np.zeros((HEIGHT, WIDTH, 3), np.uint8)
    for x, y, side in squares:
        image[y : y + side, x : x + side] = 255
    return image


def centres(found: list[RawDetection]) -> list[tuple[float, float]]:
    return sorted(((d.x1 + d.x2) / 2, (d.y1 + d.y2) / 2) for d in found)


def assert_found_once(found: list[RawDetection], squares: Sequence[tuple[int, int, int]]) -> None:
    assert len(found) == len(squares), centres(found)
    for x, y, side in squares:
        near = [d for d in found if abs((d.x1 + d.x2) / 2 - (x + side / 2)) <= 8]
        near = [d for d in near if abs((d.y1 + d.y2) / 2 - (y + side / 2)) <= 8]
        assert len(near) == 1, (x, y, side, centres(found))


def test_tile_grid_covers_the_frame_with_the_overlap() -> None:
    tiles = tile_grid(WIDTH, HEIGHT, TILES)
    xs = sorted({t.x0 for t in tiles})
    ys = sorted({t.y0 for t in tiles})
    assert len(tiles) == len(xs) * len(ys) == 7 * 4
    assert xs[0] == 0 and xs[-1] + 640 == WIDTH and ys[0] == 0 and ys[-1] + 640 == HEIGHT
    assert all(b - a <= 640 - 64 for a, b in itertools.pairwise(xs))
    assert all(b - a <= 640 - 64 for a, b in itertools.pairwise(ys))
    assert tile_grid(600, 400, TILES) == [Tile(0, 0, 600, 400, 600, 400)]


@pytest.mark.parametrize("side", [10, 20, 30])
def test_a_small_object_in_a_4k_frame_is_found_with_slicing_and_missed_without(spots: YoloDetector, side: int) -> None:
    square = (1900, 1250, side)
    image = frame(square)
    assert spots.detect(image) == []
    assert_found_once(SlicedDetector(spots, TILES).detect(image), [square])


def test_objects_on_tile_seams_are_reported_once(spots: YoloDetector) -> None:
    tiles = tile_grid(WIDTH, HEIGHT, TILES)
    second = sorted({t.x0 for t in tiles})[1]
    below = sorted({t.y0 for t in tiles})[1]
    squares = [
        (630, 300, 20),  # across tile 0's right edge
        (second - 10, 900, 20),  # across tile 1's left edge
        (630, 630, 24),  # across a corner of four tiles
        (1270, below - 12, 26),  # across a top edge
        (3000, 2000, 16),  # inside one tile
    ]
    image = frame(*squares)
    for seam in squares[:4]:
        cut_by = [t for t in tiles if t.x0 < seam[0] + seam[2] and seam[0] < t.x1 and t.y0 < seam[1] + seam[2]]
        cut_by = [t for t in cut_by if seam[1] < t.y1]
        assert len(cut_by) >= 2
    assert_found_once(SlicedDetector(spots, TILES).detect(image), squares)


def test_every_tile_of_every_frame_goes_to_the_detector_in_one_call(spots: YoloDetector) -> None:
    counting = Batches(spots)
    sliced = SlicedDetector(counting, TILES.model_copy(update={"batch": 64}))
    squares = [(100, 100, 20)], [(3000, 1500, 20)]
    found = sliced.detect_batch([frame(*squares[0]), frame(*squares[1]), np.zeros((480, 640, 3), np.uint8)])
    assert counting.calls == [2 * (28 + 1) + 1]
    assert_found_once(found[0], squares[0])
    assert_found_once(found[1], squares[1])
    assert found[2] == []
    capped = Batches(spots)
    again = SlicedDetector(capped, TILES.model_copy(update={"batch": 25})).detect_batch([frame(*squares[0])])
    assert capped.calls == [25, 4] and again == [found[0]]


def test_no_full_frame_pass_when_turned_off(spots: YoloDetector) -> None:
    counting = Batches(spots)
    SlicedDetector(counting, TILES.model_copy(update={"full_frame": False})).detect(frame())
    assert counting.calls == [28]


def test_score_threshold_is_the_inner_detectors(spots: YoloDetector) -> None:
    sliced = SlicedDetector(spots, TILES)
    before = spots.score_threshold
    sliced.score_threshold = 0.9
    assert spots.score_threshold == 0.9
    spots.score_threshold = before
    assert sliced.score_threshold == before


def det(x1: float, y1: float, x2: float, y2: float, score: float = 0.8, cls: int = 0) -> RawDetection:
    return RawDetection(x1, y1, x2, y2, score, cls, "person" if cls == 0 else "vehicle")


def test_merge_joins_the_halves_of_an_object_larger_than_the_overlap() -> None:
    left, right = det(400, 100, 640, 300, 0.7), det(533, 102, 900, 299, 0.9)
    found = merge([Piece(left, 0, True), Piece(right, 1, True)], 0.5)
    assert [(d.x1, d.y1, d.x2, d.y2, d.score) for d in found] == [(400, 100, 900, 300, 0.9)]


def test_merge_drops_a_cut_box_that_a_tile_holds_whole() -> None:
    whole, part = det(620, 300, 650, 330, 0.6), det(620, 301, 640, 329, 0.9)
    assert merge([Piece(part, 0, True), Piece(whole, 1, False)], 0.5) == [whole]


def test_merge_keeps_classes_apart_and_removes_duplicates() -> None:
    person, twin, car = det(10, 10, 40, 60, 0.9), det(11, 10, 41, 61, 0.8), det(10, 10, 40, 60, 0.7, cls=1)
    assert merge([Piece(person, 0, False), Piece(twin, 1, False), Piece(car, 1, False)], 0.5) == [person, car]
    cut_person, cut_car = det(600, 100, 640, 140), det(600, 100, 640, 140, 0.5, cls=1)
    assert merge([Piece(cut_person, 0, True), Piece(cut_car, 1, True)], 0.5) == [cut_person, cut_car]


def test_slicing_settings_parse_and_refuse_nonsense() -> None:
    assert SlicingConfig.parse("1280x720:128") == SlicingConfig(tile=(720, 1280), overlap=128)
    assert SlicingConfig.parse("640:64:nofull") == SlicingConfig(tile=(640, 640), overlap=64, full_frame=False)
    for text in ("1280x720:900", "axb:1", "640:64:maybe", "16:0"):
        with pytest.raises(ValueError):
            SlicingConfig.parse(text)
