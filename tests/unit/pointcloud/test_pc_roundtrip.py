"""Round trips through PCD, PLY and KITTI .bin, and files written or read by open3d."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import open3d as o3d
import pytest

from shared.pointcloud import PointCloud, read_point_cloud, write_point_cloud


def _cloud(n: int = 500, seed: int = 0) -> PointCloud:
    rng = np.random.default_rng(seed)
    return PointCloud(
        xyz=rng.normal(0.0, 30.0, (n, 3)).astype(np.float32),
        intensity=rng.uniform(0.0, 1.0, n).astype(np.float32),
        labels=rng.integers(-5, 2**31 - 1, n).astype(np.int32),
    )


@pytest.mark.parametrize(
    ("name", "encoding"),
    [("a.pcd", "binary"), ("a.pcd", "ascii"), ("a.ply", "binary"), ("a.ply", "ascii")],
)
def test_pcd_and_ply_round_trip_is_exact(tmp_path: Path, name: str, encoding: str) -> None:
    cloud = _cloud()
    back = read_point_cloud(write_point_cloud(tmp_path / name, cloud, encoding=encoding))  # type: ignore[arg-type]
    np.testing.assert_array_equal(back.xyz, cloud.xyz)
    assert back.intensity is not None and back.labels is not None
    np.testing.assert_array_equal(back.intensity, cloud.intensity)
    np.testing.assert_array_equal(back.labels, cloud.labels)
    assert back.dropped == 0


def test_kitti_round_trip_keeps_xyz_and_reflectance(tmp_path: Path) -> None:
    cloud = _cloud()
    path = write_point_cloud(tmp_path / "000000.bin", cloud)
    assert path.stat().st_size == 16 * len(cloud)
    back = read_point_cloud(path)
    np.testing.assert_array_equal(back.xyz, cloud.xyz)
    np.testing.assert_array_equal(back.intensity, cloud.intensity)
    assert back.labels is None


def test_cloud_without_optional_fields_round_trips(tmp_path: Path) -> None:
    xyz = np.arange(30, dtype=np.float32).reshape(10, 3)
    for name in ("b.pcd", "b.ply"):
        back = read_point_cloud(write_point_cloud(tmp_path / name, PointCloud(xyz=xyz)))
        np.testing.assert_array_equal(back.xyz, xyz)
        assert back.intensity is None and back.labels is None


def test_empty_cloud_round_trips(tmp_path: Path) -> None:
    empty = PointCloud(xyz=np.zeros((0, 3), dtype=np.float32), labels=np.zeros(0, dtype=np.int32))
    for name in ("e.pcd", "e.ply", "e.bin"):
        assert len(read_point_cloud(write_point_cloud(tmp_path / name, empty))) == 0


def test_open3d_reads_our_pcd_with_obstacle_ids(tmp_path: Path) -> None:
    cloud = _cloud(200)
    path = write_point_cloud(tmp_path / "ours.pcd", cloud)
    theirs = o3d.t.io.read_point_cloud(path)
    np.testing.assert_array_equal(theirs.point.positions.numpy(), cloud.xyz)
    np.testing.assert_array_equal(theirs.point["obstacle_id"].numpy().ravel(), cloud.labels)


def test_open3d_reads_our_ply(tmp_path: Path) -> None:
    cloud = _cloud(200)
    path = write_point_cloud(tmp_path / "ours.ply", cloud)
    np.testing.assert_array_equal(np.asarray(o3d.io.read_point_cloud(path).points), cloud.xyz)


@pytest.mark.parametrize(
    ("name", "options"),
    [
        ("c.pcd", {"compressed": True}),
        ("a.pcd", {"write_ascii": True}),
        ("b.pcd", {}),
        ("d.ply", {}),
        ("e.ply", {"write_ascii": True}),
    ],
)
def test_we_read_what_open3d_writes(tmp_path: Path, name: str, options: dict[str, bool]) -> None:
    xyz = np.random.default_rng(3).uniform(-50.0, 50.0, (300, 3))
    legacy = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz))
    assert o3d.io.write_point_cloud(
        tmp_path / name,
        legacy,
        write_ascii=options.get("write_ascii", False),
        compressed=options.get("compressed", False),
    )
    back = read_point_cloud(tmp_path / name)
    np.testing.assert_allclose(back.xyz, xyz, atol=1e-4)
