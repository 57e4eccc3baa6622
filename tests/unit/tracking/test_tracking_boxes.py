"""Boxes: overlap, distance and the validation of a start box."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.tracking.boxes import InvalidBox, center_distance, inside_fraction, iou, iou_matrix, validate_box


def test_iou_of_known_boxes() -> None:
    assert iou((0, 0, 10, 10), (0, 0, 10, 10)) == pytest.approx(1.0)
    assert iou((0, 0, 10, 10), (5, 0, 10, 10)) == pytest.approx(50 / 150)
    assert iou((0, 0, 10, 10), (20, 20, 5, 5)) == 0.0
    assert iou((0, 0, 0, 10), (0, 0, 0, 10)) == 0.0


def test_iou_matrix_agrees_with_pairwise_iou() -> None:
    rng = np.random.default_rng(3)
    a = np.column_stack([rng.uniform(0, 50, (5, 2)), rng.uniform(1, 30, (5, 2))])
    b = np.column_stack([rng.uniform(0, 50, (4, 2)), rng.uniform(1, 30, (4, 2))])
    m = iou_matrix(a, b)
    assert m.shape == (5, 4)
    for i in range(5):
        for j in range(4):
            assert m[i, j] == pytest.approx(iou(tuple(a[i]), tuple(b[j])))
    assert iou_matrix(np.zeros((0, 4)), b).shape == (0, 4)


def test_distance_and_inside_fraction() -> None:
    assert center_distance((0, 0, 10, 10), (3, 4, 10, 10)) == pytest.approx(5.0)
    assert inside_fraction((90, 0, 20, 10), 100, 100) == pytest.approx(0.5)
    assert inside_fraction((200, 0, 20, 10), 100, 100) == 0.0


@pytest.mark.parametrize(
    ("box", "words"),
    [
        ((10, 10, 0, 20), "empty"),
        ((10, 10, -5, 20), "negative"),
        ((math.nan, 10, 20, 20), "finite"),
        ((10, 10, math.inf, 20), "finite"),
        ((10, 10, 2, 2), "smaller"),
        ((150, 10, 20, 20), "outside"),
        ((-10, 10, 20, 20), "outside"),
        ((10, 90, 20, 20), "outside"),
        ((1, 2, 3), "4 values"),
        (("a", 2, 3, 4), "numbers"),
    ],
)
def test_invalid_boxes_are_refused_with_the_reason(box: tuple, words: str) -> None:
    with pytest.raises(InvalidBox, match=words):
        validate_box(box, 160, 100, min_size=4, tolerance=1)


def test_valid_box_within_tolerance_is_clipped_to_the_frame() -> None:
    assert validate_box((-0.5, 10, 20.5, 20), 160, 100, min_size=4, tolerance=1) == (0.0, 10.0, 20.0, 20.0)
    assert validate_box((140, 80, 20, 20), 160, 100, min_size=4, tolerance=0) == (140.0, 80.0, 20.0, 20.0)
