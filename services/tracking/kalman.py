"""Constant-velocity Kalman filter of an image box (centre x, centre y, width, height and their rates)."""

from __future__ import annotations

import logging

import numpy as np

from services.tracking.boxes import Box

logger = logging.getLogger(__name__)

_F = np.eye(8)
_F[:4, 4:] = np.eye(4)
_H = np.eye(4, 8)


class BoxKalman:
    """One box's state; noise scales with the box size so small and large targets behave alike."""

    def __init__(self, box: Box, position_noise: float = 0.05, velocity_noise: float = 0.00625) -> None:
        self.position_noise = position_noise
        self.velocity_noise = velocity_noise
        x, y, w, h = box
        self.mean = np.array([x + w / 2.0, y + h / 2.0, w, h, 0.0, 0.0, 0.0, 0.0])
        scale = np.array([w, h, w, h])
        std = np.concatenate([2.0 * position_noise * scale, 10.0 * velocity_noise * scale])
        self.cov = np.diag(std**2)

    @property
    def box(self) -> Box:
        """The current estimate as x, y, w, h."""
        cx, cy, w, h = self.mean[:4]
        return (float(cx - w / 2.0), float(cy - h / 2.0), float(w), float(h))

    def _scale(self) -> np.ndarray:
        w, h = max(self.mean[2], 1.0), max(self.mean[3], 1.0)
        return np.array([w, h, w, h])

    def predict(self, *, freeze_size: bool = False) -> None:
        """Advance one frame; ``freeze_size`` stops size changes (for targets not seen lately)."""
        if freeze_size:
            self.mean[6:] = 0.0
        scale = self._scale()
        q = np.diag(np.concatenate([self.position_noise * scale, self.velocity_noise * scale]) ** 2)
        self.mean = _F @ self.mean
        self.cov = _F @ self.cov @ _F.T + q

    def update(self, box: Box) -> None:
        """Correct the estimate with a measured box."""
        x, y, w, h = box
        z = np.array([x + w / 2.0, y + h / 2.0, w, h])
        r = np.diag((self.position_noise * self._scale()) ** 2)
        s = _H @ self.cov @ _H.T + r
        gain = np.linalg.solve(s, _H @ self.cov).T
        self.mean = self.mean + gain @ (z - _H @ self.mean)
        self.cov = self.cov - gain @ s @ gain.T

    def warp(self, affine: np.ndarray) -> None:
        """Move the state by a 2 x 3 image transform (the camera's motion since the last frame)."""
        m, t = affine[:, :2], affine[:, 2]
        s = float(np.sqrt(abs(np.linalg.det(m))))
        transform = np.zeros((8, 8))
        transform[0:2, 0:2] = m
        transform[2:4, 2:4] = s * np.eye(2)
        transform[4:6, 4:6] = m
        transform[6:8, 6:8] = s * np.eye(2)
        self.mean = transform @ self.mean
        self.mean[:2] += t
        self.cov = transform @ self.cov @ transform.T
