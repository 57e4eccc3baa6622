"""The OBIA thermal rule on synthetic thermal frames with blobs of known size."""

from __future__ import annotations

import numpy as np
import pytest

from services.detection.obia import ObiaConfig, ObiaDetector


def frame() -> np.ndarray:
    return np.full((240, 320), 60, np.uint8)


def boxes(found: list) -> list[tuple[float, float, float, float, str]]:
    return sorted((d.x1, d.y1, d.x2, d.y2, d.label) for d in found)


def test_paper_defaults() -> None:
    cfg = ObiaConfig()
    assert (cfg.threshold, cfg.dilation_px, cfg.min_area, cfg.max_area) == (170, 20, 10, 30_000)


def test_person_and_vehicle_blobs_give_tight_boxes_and_classes() -> None:
    image = frame()
    image[20:40, 30:38] = 220  # 8 x 20 = 160 px: a person
    image[100:140, 150:190] = 240  # 40 x 40 = 1600 px box: a vehicle
    found = ObiaDetector().detect(image)
    assert boxes(found) == [(30.0, 20.0, 38.0, 40.0, "person"), (150.0, 100.0, 190.0, 140.0, "vehicle")]
    person = next(d for d in found if d.label == "person")
    assert person.score == pytest.approx((220 - 170) / (255 - 170))
    assert person.class_id == 0


def test_threshold_is_strict_and_area_limits_apply() -> None:
    image = frame()
    image[10:30, 10:20] = 170  # exactly at the threshold: not hot
    image[100:103, 100:103] = 250  # 9 px: under the 10 px minimum
    image[200:202, 200:205] = 250  # 10 px: kept
    assert boxes(ObiaDetector().detect(image)) == [(200.0, 200.0, 205.0, 202.0, "person")]
    big = np.full((240, 320), 250, np.uint8)  # 76,800 hot pixels: over 30,000
    assert ObiaDetector().detect(big) == []
    assert len(ObiaDetector(ObiaConfig(max_area=100_000)).detect(big)) == 1


def test_dilation_joins_fragments_closer_than_the_element() -> None:
    image = frame()
    image[50:60, 50:56] = 200
    image[50:60, 66:72] = 200  # 10 px gap: joined by a 20 px element
    image[150:160, 50:56] = 200
    image[150:160, 86:92] = 200  # 30 px gap: stays apart
    found = boxes(ObiaDetector().detect(image))
    assert (50.0, 50.0, 72.0, 60.0, "person") in found
    assert len(found) == 3
    assert len(ObiaDetector(ObiaConfig(dilation_px=0)).detect(image)) == 4


def test_region_boxes_and_colour_input() -> None:
    image = frame()
    image[100:110, 100:110] = 230
    region = ObiaDetector(ObiaConfig(box_of="region")).detect(image)
    assert region[0].x1 < 100 and region[0].x2 > 110  # the dilated region is larger
    bgr = np.repeat(image[:, :, None], 3, axis=2)
    assert boxes(ObiaDetector().detect(bgr)) == [(100.0, 100.0, 110.0, 110.0, "person")]
    assert ObiaDetector().detect_batch([image, frame()])[1] == []
