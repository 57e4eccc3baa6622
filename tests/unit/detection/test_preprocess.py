"""Letterbox geometry, its inverse, and the input tensor."""

from __future__ import annotations

import numpy as np
import pytest

from services.detection.preprocess import PreprocessConfig, letterbox, to_tensor


def test_letterbox_scales_and_centres() -> None:
    image = np.full((480, 640, 3), 7, np.uint8)
    out, m = letterbox(image, (320, 320), PreprocessConfig())
    assert out.shape == (320, 320, 3)
    assert (m.scale_x, m.scale_y, m.pad_x, m.pad_y) == (0.5, 0.5, 0.0, 40.0)
    assert out[39, 10].tolist() == [114, 114, 114] and out[40, 10].tolist() == [7, 7, 7]
    assert out[279, 10].tolist() == [7, 7, 7] and out[280, 10].tolist() == [114, 114, 114]


def test_round_trip_maps_boxes_back_exactly() -> None:
    image = np.zeros((512, 640), np.uint8)
    _, m = letterbox(image, (320, 384), PreprocessConfig())
    boxes = np.array([[10.0, 20.0, 110.5, 300.25], [0.0, 0.0, 640.0, 512.0]])
    assert m.to_image(m.to_input(boxes)) == pytest.approx(boxes)
    assert m.to_input(boxes)[1].tolist() == pytest.approx([0.0, 6.0, 384.0, 313.0])  # 307 rows, 6 + 7 padding


def test_stride_padding_and_plain_resize_and_corner_padding() -> None:
    image = np.zeros((480, 640, 3), np.uint8)
    out, m = letterbox(image, (320, 320), PreprocessConfig(stride_pad=True, stride=32))
    assert out.shape == (256, 320, 3) and m.pad_y == 8.0
    out, m = letterbox(image, (320, 320), PreprocessConfig(keep_ratio=False))
    assert out.shape == (320, 320, 3) and (m.scale_x, m.scale_y, m.pad_y) == (0.5, 320 / 480, 0.0)
    out, m = letterbox(image, (320, 320), PreprocessConfig(centre=False))
    assert (m.pad_x, m.pad_y) == (0.0, 0.0) and out[300, 0].tolist() == [114, 114, 114]


def test_no_scale_up_keeps_small_images() -> None:
    out, m = letterbox(np.zeros((100, 200), np.uint8), (320, 320), PreprocessConfig(scale_up=False))
    assert out.shape == (320, 320) and m.scale_x == 1.0 and (m.pad_x, m.pad_y) == (60.0, 110.0)


def test_tensor_channel_order_and_normalisation() -> None:
    bgr = np.zeros((2, 2, 3), np.uint8)
    bgr[..., 0], bgr[..., 2] = 255, 51  # blue 255, red 51
    rgb = to_tensor(bgr, 3, PreprocessConfig())
    assert rgb.shape == (3, 2, 2) and rgb.dtype == np.float32
    assert rgb[0, 0, 0] == pytest.approx(0.2) and rgb[2, 0, 0] == pytest.approx(1.0)
    assert to_tensor(bgr, 3, PreprocessConfig(rgb=False))[0, 0, 0] == pytest.approx(1.0)
    norm = to_tensor(bgr, 3, PreprocessConfig(mean=(0.1, 0.0, 0.0), std=(0.5, 1.0, 1.0)))
    assert norm[0, 0, 0] == pytest.approx((0.2 - 0.1) / 0.5)
    grey = to_tensor(np.full((2, 2), 255, np.uint8), 1, PreprocessConfig())
    assert grey.shape == (1, 2, 2) and grey.max() == pytest.approx(1.0)
    assert to_tensor(np.full((2, 2), 255, np.uint8), 3, PreprocessConfig()).shape == (3, 2, 2)


@pytest.mark.parametrize("rgb", [True, False])
def test_tensor_equals_the_plain_formula_on_a_real_sized_frame(rgb: bool) -> None:
    image = np.random.default_rng(3).integers(0, 256, (544, 960, 3), dtype=np.uint8)
    config = PreprocessConfig(rgb=rgb, mean=(0.485, 0.456, 0.406), std=(0.229, 0.224, 0.225))
    fed = image[:, :, ::-1] if rgb else image
    expected = ((fed.astype(np.float64) * config.scale - config.mean) / config.std).transpose(2, 0, 1)
    got = to_tensor(image, 3, config)
    assert got.dtype == np.float32 and got.flags.c_contiguous and got.shape == (3, 544, 960)
    assert np.abs(got - expected).max() < 1e-5
    grey = to_tensor(image[:, :, 0], 1, PreprocessConfig(mean=(0.5, 0, 0), std=(0.25, 1, 1)))
    assert np.abs(grey[0] - (image[:, :, 0] / 255 - 0.5) / 0.25).max() < 1e-5
