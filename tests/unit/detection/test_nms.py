"""Greedy NMS, per class and across classes."""

from __future__ import annotations

import numpy as np

from services.detection.nms import batched_nms, box_iou, nms, pairwise_iou


def test_iou_by_hand() -> None:
    a = np.array([0.0, 0.0, 10.0, 10.0])
    b = np.array([[5.0, 0.0, 15.0, 10.0], [20.0, 20.0, 30.0, 30.0], [0.0, 0.0, 10.0, 10.0]])
    assert box_iou(a, b).tolist() == [50 / 150, 0.0, 1.0]
    assert pairwise_iou(b, b).diagonal().tolist() == [1.0, 1.0, 1.0]
    assert pairwise_iou(np.zeros((0, 4)), b).shape == (0, 3)


def test_nms_keeps_best_and_drops_overlaps_above_threshold() -> None:
    boxes = np.array([[0, 0, 10, 10], [1, 0, 11, 10], [20, 20, 30, 30], [3, 0, 13, 10]], float)
    scores = np.array([0.8, 0.9, 0.7, 0.6])
    # box 1 (0.9) suppresses box 0 (IoU 0.82) and box 3 (IoU 0.67 > 0.5); box 2 stands alone.
    assert nms(boxes, scores, 0.5).tolist() == [1, 2]
    # at 0.7 box 3 (IoU 0.67 with box 1) survives.
    assert nms(boxes, scores, 0.7).tolist() == [1, 2, 3]


def test_batched_nms_is_class_aware() -> None:
    boxes = np.array([[0, 0, 10, 10], [0, 0, 10, 10], [0, 0, 10, 10]], float)
    scores = np.array([0.9, 0.8, 0.7])
    classes = np.array([0, 1, 0])
    assert batched_nms(boxes, scores, classes, 0.5).tolist() == [0, 1]
    assert batched_nms(boxes, scores, classes, 0.5, class_agnostic=True).tolist() == [0]
    assert batched_nms(np.zeros((0, 4)), np.zeros(0), np.zeros(0, int), 0.5).tolist() == []


def test_batched_nms_separates_classes_with_negative_coordinates() -> None:
    boxes = np.array([[-50, -50, 40, 40], [-50, -50, 40, 40]], float)
    assert sorted(batched_nms(boxes, np.array([0.5, 0.6]), np.array([3, 4]), 0.1).tolist()) == [0, 1]
