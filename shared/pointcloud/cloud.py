"""The in-memory point cloud every reader returns and every writer takes."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

logger = logging.getLogger(__name__)

INTENSITY_NAMES = ("intensity", "reflectance", "reflectivity", "scalar_intensity", "i")
"""Field names read as per-point intensity, in order of preference."""
LABEL_NAMES = ("obstacle_id", "label", "object_id", "instance_id", "instance", "scalar_label")
"""Field names read as per-point integer labels (obstacle ids), in order of preference."""


class PointCloudError(ValueError):
    """A point-cloud file or buffer that cannot be read or written, with the reason."""


@dataclass(frozen=True)
class PointCloud:
    """Points ``xyz`` (float32, N x 3) with optional float32 ``intensity`` and int32 ``labels`` (N,).

    ``dropped`` counts the non-finite points removed when the cloud was built with :meth:`from_arrays`.
    """

    xyz: NDArray[np.float32]
    intensity: NDArray[np.float32] | None = None
    labels: NDArray[np.int32] | None = None
    dropped: int = 0

    def __post_init__(self) -> None:
        xyz = np.ascontiguousarray(self.xyz, dtype=np.float32)
        if xyz.ndim != 2 or xyz.shape[1] != 3:
            raise PointCloudError(f"xyz must have shape (N, 3), got {xyz.shape}")
        n = xyz.shape[0]
        object.__setattr__(self, "xyz", xyz)
        if self.intensity is not None:
            object.__setattr__(self, "intensity", _column(self.intensity, np.float32, n, "intensity"))
        if self.labels is not None:
            object.__setattr__(self, "labels", _column(self.labels, np.int32, n, "labels"))
        if self.dropped < 0:
            raise PointCloudError(f"dropped must be >= 0, got {self.dropped}")

    def __len__(self) -> int:
        return int(self.xyz.shape[0])

    @classmethod
    def from_arrays(
        cls, xyz: ArrayLike, intensity: ArrayLike | None = None, labels: ArrayLike | None = None
    ) -> PointCloud:
        """Build a cloud, dropping (and counting) points whose coordinates or intensity are NaN or inf."""
        xyz_a = np.asarray(xyz, dtype=np.float64)
        if xyz_a.ndim != 2 or xyz_a.shape[1] != 3:
            raise PointCloudError(f"xyz must have shape (N, 3), got {xyz_a.shape}")
        keep = np.isfinite(xyz_a).all(axis=1)
        inten = None if intensity is None else np.asarray(intensity, dtype=np.float64).reshape(-1)
        if inten is not None:
            if inten.shape[0] != xyz_a.shape[0]:
                raise PointCloudError(f"intensity has {inten.shape[0]} values for {xyz_a.shape[0]} points")
            keep &= np.isfinite(inten)
        lab_raw = None if labels is None else np.asarray(labels).reshape(-1)
        if lab_raw is not None and lab_raw.shape[0] != xyz_a.shape[0]:
            raise PointCloudError(f"labels has {lab_raw.shape[0]} values for {xyz_a.shape[0]} points")
        lab = None if lab_raw is None else _as_labels(lab_raw[keep])
        dropped = int(keep.size - np.count_nonzero(keep))
        if dropped:
            logger.debug("dropped %d non-finite points of %d", dropped, keep.size)
        return cls(
            xyz=xyz_a[keep].astype(np.float32),
            intensity=None if inten is None else inten[keep].astype(np.float32),
            labels=lab,
            dropped=dropped,
        )


def _column(values: ArrayLike, dtype: type[np.generic], n: int, name: str) -> NDArray:
    arr = np.asarray(values)
    if arr.ndim != 1 or arr.shape[0] != n:
        raise PointCloudError(f"{name} must have shape ({n},), got {arr.shape}")
    if np.issubdtype(dtype, np.integer) and not np.issubdtype(arr.dtype, np.integer):
        raise PointCloudError(f"{name} must be integers, got {arr.dtype}")
    return np.ascontiguousarray(arr, dtype=dtype)


def _as_labels(values: ArrayLike) -> NDArray[np.int32]:
    """Labels as int32; float labels are accepted when integral (tools store labels as float fields)."""
    arr = np.asarray(values)
    if arr.size == 0:
        return arr.astype(np.int32)
    integral = np.issubdtype(arr.dtype, np.integer) or (
        np.issubdtype(arr.dtype, np.floating) and bool(np.all(np.isfinite(arr) & (arr == np.round(arr))))
    )
    if not integral:
        raise PointCloudError(f"labels must be integers, got non-integral {arr.dtype} values")
    info = np.iinfo(np.int32)
    if arr.min() < info.min or arr.max() > info.max:
        raise PointCloudError(f"labels outside the int32 range: [{arr.min()}, {arr.max()}]")
    return arr.astype(np.int32)


def pick_field(names: list[str], candidates: tuple[str, ...]) -> str | None:
    """The first of ``candidates`` present in ``names`` (case-insensitive), as spelled in ``names``."""
    lower = {name.lower(): name for name in names}
    for candidate in candidates:
        if candidate in lower:
            return lower[candidate]
    return None
