"""Reading and writing point-cloud files, the format chosen from the content and the file extension."""

from __future__ import annotations

import logging
from enum import StrEnum
from pathlib import Path
from typing import Literal

from shared.pointcloud.cloud import PointCloud, PointCloudError
from shared.pointcloud.kitti import decode_kitti, encode_kitti
from shared.pointcloud.pcd import decode_pcd, encode_pcd, is_pcd
from shared.pointcloud.ply import decode_ply, encode_ply, is_ply

logger = logging.getLogger(__name__)


class CloudFormat(StrEnum):
    """The point-cloud file formats this package reads and writes."""

    PCD = "pcd"
    PLY = "ply"
    KITTI = "kitti"


_EXTENSIONS = {".pcd": CloudFormat.PCD, ".ply": CloudFormat.PLY, ".bin": CloudFormat.KITTI}
_SNIFF_BYTES = 256


def detect_format(data: bytes, name: str = "") -> CloudFormat:
    """The format of ``data``: a PLY or PCD header wins over the extension of ``name``; headerless is KITTI."""
    head = data[:_SNIFF_BYTES]
    by_extension = _EXTENSIONS.get(Path(name).suffix.lower())
    found = CloudFormat.PLY if is_ply(head) else CloudFormat.PCD if is_pcd(head) else None
    if found is not None:
        if by_extension is not None and by_extension != found:
            logger.warning("%s has a %s extension but %s content; read as %s", name, by_extension, found, found)
        return found
    if by_extension == CloudFormat.KITTI:
        return CloudFormat.KITTI
    if by_extension is not None:
        raise PointCloudError(f"{name or 'data'}: no {by_extension.value.upper()} header found")
    raise PointCloudError(f"{name or 'data'}: unknown point-cloud format (expected PCD, PLY or KITTI .bin)")


def read_point_cloud(path: str | Path) -> PointCloud:
    """Read a PCD, PLY or KITTI ``.bin`` file; errors name the file and the reason."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise PointCloudError(f"{path}: cannot read: {exc}") from exc
    if not data and path.suffix.lower() != ".bin":
        raise PointCloudError(f"{path}: empty file")
    fmt = detect_format(data, path.name)
    try:
        cloud = {CloudFormat.PCD: decode_pcd, CloudFormat.PLY: decode_ply, CloudFormat.KITTI: decode_kitti}[fmt](data)
    except PointCloudError as exc:
        raise PointCloudError(f"{path}: {exc}") from exc
    if cloud.dropped:
        logger.info("%s: dropped %d non-finite points", path, cloud.dropped)
    return cloud


def write_point_cloud(path: str | Path, cloud: PointCloud, *, encoding: Literal["binary", "ascii"] = "binary") -> Path:
    """Write ``cloud`` in the format of the extension (``.pcd``, ``.ply`` or ``.bin``); returns the path."""
    path = Path(path)
    fmt = _EXTENSIONS.get(path.suffix.lower())
    if fmt is None:
        raise PointCloudError(f"{path}: unknown extension (use .pcd, .ply or .bin)")
    if fmt == CloudFormat.PCD:
        data = encode_pcd(cloud, encoding=encoding)
    elif fmt == CloudFormat.PLY:
        data = encode_ply(cloud, encoding=encoding)
    else:
        if encoding != "binary":
            raise PointCloudError(f"{path}: KITTI .bin is binary only")
        data = encode_kitti(cloud)
    path.write_bytes(data)
    return path
