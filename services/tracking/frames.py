"""Frames as the tracking service keeps them: JPEG bytes decoded on demand, or pixels already decoded."""

from __future__ import annotations

import logging
from collections.abc import Hashable

import cv2
import numpy as np

logger = logging.getLogger(__name__)


class FrameDecodeError(ValueError):
    """Bytes that are not a decodable image."""


def decode_jpeg(data: bytes) -> np.ndarray:
    """Decode JPEG (or any image OpenCV reads) bytes to a BGR array."""
    image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise FrameDecodeError(f"could not decode {len(data)} bytes as an image")
    return image


class Frame:
    """One camera frame, named by ``key`` (the frame header's id or sequence number)."""

    def __init__(
        self,
        key: Hashable,
        *,
        jpeg: bytes | None = None,
        image: np.ndarray | None = None,
        size: tuple[int, int] | None = None,
    ) -> None:
        if jpeg is None and image is None:
            raise ValueError("a frame needs JPEG bytes or an image")
        self.key = key
        self._jpeg = jpeg
        self._image = image
        if size is None:
            height, width = self.image.shape[:2]
            size = (width, height)
        self.width, self.height = size

    @property
    def image(self) -> np.ndarray:
        """The pixels, decoded on first use and kept until :meth:`release`."""
        if self._image is None:
            assert self._jpeg is not None
            self._image = decode_jpeg(self._jpeg)
        return self._image

    def release(self) -> None:
        """Drop decoded pixels that can be decoded again from the JPEG bytes."""
        if self._jpeg is not None:
            self._image = None
