"""Header variants, field names, NaN/inf handling and format detection."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from shared.pointcloud import CloudFormat, PointCloud, PointCloudError, detect_format, read_point_cloud

_PCD_HEAD = """# .PCD v0.7 - Point Cloud Data file format
VERSION 0.7
FIELDS {fields}
SIZE {sizes}
TYPE {types}
COUNT {counts}
WIDTH {n}
HEIGHT 1
VIEWPOINT 0 0 0 1 0 0 0
POINTS {n}
DATA {data}
"""


def _pcd_head(fields: str, sizes: str, types: str, counts: str, n: int, data: str) -> bytes:
    return _PCD_HEAD.format(fields=fields, sizes=sizes, types=types, counts=counts, n=n, data=data).encode()


def test_ascii_pcd_with_extra_fields_and_label_name(tmp_path: Path) -> None:
    head = _pcd_head("x y z rgb normal label", "4 4 4 4 4 2", "F F F F F U", "1 1 1 1 3 1", 3, "ascii")
    rows = "1 2 3 0.5 0 0 1 7\n4 5 6 0.5 0 1 0 8\n-1 -2 -3.5 0.5 1 0 0 65535\n"
    (tmp_path / "x.pcd").write_bytes(head + rows.encode())
    cloud = read_point_cloud(tmp_path / "x.pcd")
    np.testing.assert_array_equal(cloud.xyz, [[1, 2, 3], [4, 5, 6], [-1, -2, -3.5]])
    assert cloud.intensity is None
    assert cloud.labels is not None and cloud.labels.tolist() == [7, 8, 65535]


def test_binary_pcd_with_padding_and_double_fields(tmp_path: Path) -> None:
    n = 4
    table = np.zeros(n, dtype=[("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("_", "<u1", (3,)), ("intensity", "<u2")])
    table["x"], table["y"], table["z"] = np.arange(n), -np.arange(n), 0.5
    table["intensity"] = [0, 10, 200, 65535]
    head = _pcd_head("x y z _ intensity", "8 8 8 1 2", "F F F U U", "1 1 1 3 1", n, "binary")
    (tmp_path / "d.pcd").write_bytes(head + table.tobytes())
    cloud = read_point_cloud(tmp_path / "d.pcd")
    np.testing.assert_array_equal(cloud.xyz[:, 0], np.arange(n))
    np.testing.assert_array_equal(cloud.intensity, [0, 10, 200, 65535])


def test_ply_ascii_with_faces_after_vertices_and_float_labels(tmp_path: Path) -> None:
    text = (
        "ply\nformat ascii 1.0\ncomment from a tool\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nproperty float scalar_intensity\nproperty float scalar_label\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0 0.1 3\n1 0 0 0.2 3\n0 1 0 0.3 12\n3 0 1 2\n"
    )
    (tmp_path / "m.ply").write_text(text)
    cloud = read_point_cloud(tmp_path / "m.ply")
    assert len(cloud) == 3
    assert cloud.intensity is not None
    np.testing.assert_allclose(cloud.intensity, np.array([0.1, 0.2, 0.3]), rtol=1e-6)
    assert cloud.labels is not None and cloud.labels.tolist() == [3, 3, 12]


def test_ply_big_endian_after_a_fixed_size_element(tmp_path: Path) -> None:
    head = (
        b"ply\nformat binary_big_endian 1.0\nelement camera 1\nproperty float fx\n"
        b"element vertex 2\nproperty double x\nproperty double y\nproperty double z\nproperty int label\nend_header\n"
    )
    body = struct.pack(">f", 500.0) + struct.pack(">dddi", 1.0, 2.0, 3.0, 42) + struct.pack(">dddi", 4.0, 5.0, 6.0, 43)
    (tmp_path / "be.ply").write_bytes(head + body)
    cloud = read_point_cloud(tmp_path / "be.ply")
    np.testing.assert_array_equal(cloud.xyz, [[1, 2, 3], [4, 5, 6]])
    assert cloud.labels is not None and cloud.labels.tolist() == [42, 43]


def test_non_finite_points_are_dropped_and_counted(tmp_path: Path) -> None:
    head = _pcd_head("x y z intensity", "4 4 4 4", "F F F F", "1 1 1 1", 4, "ascii")
    (tmp_path / "nan.pcd").write_bytes(head + b"1 1 1 0.5\nnan nan nan 0.5\n2 inf 2 0.5\n3 3 3 nan\n")
    cloud = read_point_cloud(tmp_path / "nan.pcd")
    assert len(cloud) == 1 and cloud.dropped == 3
    records = np.array([[1, 2, 3, 0.1], [np.nan, 0, 0, 0.2], [4, 5, 6, 0.3]], dtype="<f4")
    (tmp_path / "nan.bin").write_bytes(records.tobytes())
    kitti = read_point_cloud(tmp_path / "nan.bin")
    assert len(kitti) == 2 and kitti.dropped == 1
    assert kitti.intensity is not None
    np.testing.assert_allclose(kitti.intensity, np.array([0.1, 0.3]), rtol=1e-6)


def test_from_arrays_keeps_labels_aligned_with_kept_points() -> None:
    cloud = PointCloud.from_arrays(np.array([[0, 0, 0], [np.inf, 0, 0], [1, 1, 1]]), labels=[5, 6, 7])
    assert cloud.labels is not None and cloud.labels.tolist() == [5, 7]
    assert cloud.dropped == 1


def test_format_comes_from_content_before_extension() -> None:
    ply = b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nend_header\n"
    assert detect_format(ply, "scan.pcd") == CloudFormat.PLY
    assert detect_format(b"VERSION 0.7\nFIELDS x y z\n", "scan.dat") == CloudFormat.PCD
    assert detect_format(b"\x00" * 32, "0001.bin") == CloudFormat.KITTI
    with pytest.raises(PointCloudError, match="unknown point-cloud format"):
        detect_format(b"\x00" * 32, "scan.xyz")


def test_point_cloud_validates_shapes() -> None:
    with pytest.raises(PointCloudError, match=r"shape \(N, 3\)"):
        PointCloud(xyz=np.zeros((4, 2), dtype=np.float32))
    with pytest.raises(PointCloudError, match="intensity"):
        PointCloud(xyz=np.zeros((4, 3), dtype=np.float32), intensity=np.zeros(3, dtype=np.float32))
    with pytest.raises(PointCloudError, match="integers"):
        PointCloud(xyz=np.zeros((2, 3), dtype=np.float32), labels=np.array([0.5, 1.0]))
    with pytest.raises(PointCloudError, match="int32 range"):
        PointCloud.from_arrays(np.zeros((1, 3)), labels=np.array([2**32 - 1], dtype=np.uint32))
