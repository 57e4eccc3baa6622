"""Point-cloud file formats (PCD, PLY, KITTI ``.bin``) read into and written from one :class:`PointCloud`."""

from shared.pointcloud.cloud import PointCloud, PointCloudError
from shared.pointcloud.io import CloudFormat, detect_format, read_point_cloud, write_point_cloud
from shared.pointcloud.kitti import decode_kitti, encode_kitti
from shared.pointcloud.pcd import decode_pcd, encode_pcd
from shared.pointcloud.ply import decode_ply, encode_ply

__all__ = [
    "CloudFormat",
    "PointCloud",
    "PointCloudError",
    "decode_kitti",
    "decode_pcd",
    "decode_ply",
    "detect_format",
    "encode_kitti",
    "encode_pcd",
    "encode_ply",
    "read_point_cloud",
    "write_point_cloud",
]
