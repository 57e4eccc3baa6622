"""KITTI Velodyne scans (``.bin``): consecutive little-endian float32 records ``x, y, z, reflectance``."""

from __future__ import annotations

import logging

import numpy as np

from shared.pointcloud.cloud import PointCloud, PointCloudError

logger = logging.getLogger(__name__)

RECORD_BYTES = 16


def decode_kitti(data: bytes) -> PointCloud:
    """Decode a KITTI ``.bin`` scan; the reflectance becomes the intensity."""
    if len(data) % RECORD_BYTES:
        raise PointCloudError(
            f"KITTI .bin size {len(data)} is not a multiple of {RECORD_BYTES} bytes (float32 x, y, z, reflectance)"
        )
    records = np.frombuffer(data, dtype="<f4").reshape(-1, 4)
    return PointCloud.from_arrays(records[:, :3], intensity=records[:, 3])


def encode_kitti(cloud: PointCloud) -> bytes:
    """Encode ``cloud`` as a KITTI ``.bin`` scan (intensity 0 when absent); the format has no labels."""
    if cloud.labels is not None:
        logger.warning("KITTI .bin has no label field: %d labels not written", len(cloud))
    records = np.zeros((len(cloud), 4), dtype="<f4")
    records[:, :3] = cloud.xyz
    if cloud.intensity is not None:
        records[:, 3] = cloud.intensity
    return records.tobytes()
