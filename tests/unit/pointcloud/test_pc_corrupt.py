"""Corrupt and truncated files are refused with an error naming the file and the reason."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from shared.pointcloud import PointCloud, PointCloudError, encode_pcd, encode_ply, read_point_cloud

_GOOD = PointCloud(xyz=np.arange(30, dtype=np.float32).reshape(10, 3), labels=np.arange(10, dtype=np.int32))
_HEAD = b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\n"


def _compressed(raw_size: int, payload: bytes) -> bytes:
    head = _HEAD.replace(b"WIDTH 2", b"WIDTH 1").replace(b"POINTS 2", b"POINTS 1")
    return head + b"DATA binary_compressed\n" + struct.pack("<II", len(payload), raw_size) + payload


CASES = {
    "truncated.pcd": (encode_pcd(_GOOD)[:-7], "truncated"),
    "nodata.pcd": (_HEAD, "no DATA line"),
    "noz.pcd": (b"FIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nPOINTS 1\nDATA ascii\n1 2\n", "no scalar field 'z'"),
    "rows.pcd": (_HEAD + b"DATA ascii\n1 2 3\n", "has 1 rows"),
    "text.pcd": (_HEAD + b"DATA ascii\n1 2 3\n4 five 6\n", "not numeric"),
    "type.pcd": (_HEAD.replace(b"TYPE F F F", b"TYPE F F Q") + b"DATA binary\n", "unsupported TYPE"),
    "count.pcd": (_HEAD.replace(b"POINTS 2", b"POINTS 3") + b"DATA binary\n", "WIDTH x HEIGHT"),
    "encoding.pcd": (_HEAD + b"DATA zstd\n", "unsupported PCD DATA"),
    "lzf.pcd": (_compressed(12, b"\x1f\x00"), "corrupt LZF"),
    "lzfref.pcd": (_compressed(12, b"\x00A\xe0\xff\x10"), "corrupt LZF"),
    "lzfsize.pcd": (_compressed(16, b"\x0b" + b"\x00" * 12), "the fields need 12"),
    "header.ply": (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n1\n", "no end_header"),
    "truncated.ply": (encode_ply(_GOOD)[:-1], "truncated"),
    "format.ply": (b"ply\nformat binary_middle_endian 1.0\nend_header\n", "unsupported PLY format"),
    "novertex.ply": (b"ply\nformat ascii 1.0\nelement face 0\nend_header\n", "no vertex element"),
    "prop.ply": (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n1\n", "unknown PLY"),
    "rows.ply": (encode_ply(_GOOD, encoding="ascii").rsplit(b"\n", 3)[0] + b"\n", "has 8 rows"),
    "odd.bin": (b"\x00" * 20, "not a multiple of 16"),
    "empty.pcd": (b"", "empty file"),
    "junk.ply": (b"\x89PNG\r\n\x1a\n" + b"\x00" * 40, "no PLY header"),
    "junk.las": (b"LASF" + b"\x00" * 40, "unknown point-cloud format"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_corrupt_file_is_refused_clearly(tmp_path: Path, name: str) -> None:
    data, reason = CASES[name]
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(PointCloudError) as err:
        read_point_cloud(path)
    assert name in str(err.value)
    assert reason in str(err.value)


def test_missing_file_is_refused_clearly(tmp_path: Path) -> None:
    with pytest.raises(PointCloudError, match="cannot read"):
        read_point_cloud(tmp_path / "absent.pcd")
