"""PCD (Point Cloud Library) format: ``DATA ascii``, ``binary`` and ``binary_compressed`` read, ascii/binary written."""

from __future__ import annotations

import io
import logging
import struct
from dataclasses import dataclass
from typing import Literal

import numpy as np

from shared.pointcloud.cloud import INTENSITY_NAMES, LABEL_NAMES, PointCloud, PointCloudError, pick_field
from shared.pointcloud.lzf import lzf_decompress

logger = logging.getLogger(__name__)

_TYPES = {
    ("F", 4): "<f4",
    ("F", 8): "<f8",
    ("I", 1): "<i1",
    ("I", 2): "<i2",
    ("I", 4): "<i4",
    ("I", 8): "<i8",
    ("U", 1): "<u1",
    ("U", 2): "<u2",
    ("U", 4): "<u4",
    ("U", 8): "<u8",
}
_HEADER_KEYS = ("VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA")
_MAX_HEADER_BYTES = 65536
LABEL_FIELD = "obstacle_id"
"""Name of the per-point label field this writer emits."""


@dataclass(frozen=True)
class PcdHeader:
    """The parsed header: field layout, point count, data encoding and where the data starts."""

    fields: tuple[str, ...]
    dtype: np.dtype
    points: int
    data: str
    data_offset: int


def is_pcd(head: bytes) -> bool:
    """Whether ``head`` (the first bytes of a file) looks like a PCD header."""
    for raw in head.splitlines()[:3]:
        line = raw.strip()
        if line.startswith(b"# .PCD") or line.split(b" ")[0] in (b"VERSION", b"FIELDS"):
            return True
    return False


def parse_header(data: bytes) -> PcdHeader:
    """Parse the header lines up to and including ``DATA``."""
    values: dict[str, list[str]] = {}
    pos = 0
    while True:
        end = data.find(b"\n", pos)
        if end < 0 or pos > _MAX_HEADER_BYTES:
            raise PointCloudError("PCD header has no DATA line")
        try:
            line = data[pos:end].decode("ascii").strip()
        except UnicodeDecodeError as exc:
            raise PointCloudError(f"PCD header is not ASCII near byte {pos}") from exc
        pos = end + 1
        if not line or line.startswith("#"):
            continue
        key, *rest = line.split()
        if key not in _HEADER_KEYS:
            raise PointCloudError(f"unknown PCD header line {line!r}")
        values[key] = rest
        if key == "DATA":
            break
    return _layout(values, pos)


def _layout(values: dict[str, list[str]], offset: int) -> PcdHeader:
    for key in ("FIELDS", "SIZE", "TYPE", "DATA"):
        if key not in values:
            raise PointCloudError(f"PCD header lacks {key}")
    fields = values["FIELDS"]
    counts_raw = values.get("COUNT", ["1"] * len(fields))
    if not (len(fields) == len(values["SIZE"]) == len(values["TYPE"]) == len(counts_raw)):
        raise PointCloudError("PCD header FIELDS, SIZE, TYPE and COUNT differ in length")
    try:
        sizes = [int(v) for v in values["SIZE"]]
        counts = [int(v) for v in counts_raw]
        width = int(values.get("WIDTH", ["-1"])[0])
        height = int(values.get("HEIGHT", ["1"])[0])
        points = int(values["POINTS"][0]) if "POINTS" in values else width * height
    except (ValueError, IndexError) as exc:
        raise PointCloudError(f"PCD header has a non-integer SIZE, COUNT, WIDTH, HEIGHT or POINTS: {exc}") from exc
    if points < 0 or (width >= 0 and width * height != points):
        raise PointCloudError(f"PCD header POINTS {points} does not equal WIDTH x HEIGHT {width} x {height}")
    names: list[str] = []
    formats: list[str | tuple[str, tuple[int]]] = []
    for name, size, kind, count in zip(fields, sizes, values["TYPE"], counts, strict=True):
        np_type = _TYPES.get((kind.upper(), size))
        if np_type is None or count < 1:
            raise PointCloudError(f"PCD field {name!r} has unsupported TYPE {kind} SIZE {size} COUNT {count}")
        unique = name if name not in names else f"{name}_{len(names)}"
        names.append(unique)
        formats.append(np_type if count == 1 else (np_type, (count,)))
    data = values["DATA"][0].lower() if values["DATA"] else ""
    if data not in ("ascii", "binary", "binary_compressed"):
        raise PointCloudError(f"unsupported PCD DATA {data!r}")
    dtype = np.dtype({"names": names, "formats": formats})
    return PcdHeader(fields=tuple(names), dtype=dtype, points=points, data=data, data_offset=offset)


def decode_pcd(data: bytes) -> PointCloud:
    """Decode a whole PCD file held in ``data``."""
    header = parse_header(data)
    body = data[header.data_offset :]
    if header.data == "ascii":
        table = _ascii_rows(body, header)
    elif header.data == "binary":
        table = _binary_rows(body, header)
    else:
        table = _compressed_rows(body, header)
    return _to_cloud(table, header)


def _ascii_rows(body: bytes, header: PcdHeader) -> np.ndarray:
    width = sum(int(np.prod(header.dtype[name].shape or (1,))) for name in header.fields)
    lines = [line for line in body.decode("ascii", errors="replace").splitlines() if line.strip()]
    if len(lines) != header.points:
        raise PointCloudError(f"PCD declares {header.points} points, the ascii data has {len(lines)} rows")
    table = np.zeros(header.points, dtype=header.dtype)
    if header.points == 0:
        return table
    try:
        numbers = np.loadtxt(io.StringIO("\n".join(lines)), dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise PointCloudError(f"PCD ascii data is not numeric or rows differ in length: {exc}") from exc
    if numbers.shape[1] != width:
        raise PointCloudError(f"PCD ascii rows have {numbers.shape[1]} values, the header declares {width}")
    col = 0
    for name in header.fields:
        count = int(np.prod(header.dtype[name].shape or (1,)))
        block = numbers[:, col : col + count]
        table[name] = block[:, 0] if count == 1 else block
        col += count
    return table


def _binary_rows(body: bytes, header: PcdHeader) -> np.ndarray:
    need = header.points * header.dtype.itemsize
    if len(body) < need:
        raise PointCloudError(f"PCD binary data is truncated: {len(body)} bytes, {need} needed")
    if len(body) > need:
        logger.warning("PCD binary data has %d trailing bytes, ignored", len(body) - need)
    return np.frombuffer(body, dtype=header.dtype, count=header.points)


def _compressed_rows(body: bytes, header: PcdHeader) -> np.ndarray:
    if len(body) < 8:
        raise PointCloudError("PCD binary_compressed data lacks its size header")
    compressed, raw_size = struct.unpack("<II", body[:8])
    need = header.points * header.dtype.itemsize
    if raw_size != need:
        raise PointCloudError(f"PCD binary_compressed declares {raw_size} bytes, the fields need {need}")
    if len(body) < 8 + compressed:
        raise PointCloudError(f"PCD binary_compressed data is truncated: {len(body) - 8} of {compressed} bytes")
    raw = lzf_decompress(body[8 : 8 + compressed], raw_size) if raw_size else b""
    table = np.zeros(header.points, dtype=header.dtype)
    offset = 0
    for name in header.fields:
        sub = header.dtype[name]
        count = header.points * (sub.itemsize // sub.base.itemsize)
        column = np.frombuffer(raw, dtype=sub.base, count=count, offset=offset)
        table[name] = column.reshape((header.points, *sub.shape))
        offset += header.points * sub.itemsize
    return table


def _to_cloud(table: np.ndarray, header: PcdHeader) -> PointCloud:
    names = list(header.fields)
    for axis in ("x", "y", "z"):
        if axis not in names or table.dtype[axis].shape:
            raise PointCloudError(f"PCD has no scalar field {axis!r} (fields: {' '.join(names)})")
    xyz = np.stack([table["x"], table["y"], table["z"]], axis=1)
    inten_name = pick_field(names, INTENSITY_NAMES)
    label_name = pick_field(names, LABEL_NAMES)
    return PointCloud.from_arrays(
        xyz,
        intensity=None if inten_name is None else table[inten_name],
        labels=None if label_name is None else table[label_name],
    )


def encode_pcd(cloud: PointCloud, *, encoding: Literal["binary", "ascii"] = "binary") -> bytes:
    """Encode ``cloud`` as PCD v0.7; labels go to the ``obstacle_id`` field (int32)."""
    names = ["x", "y", "z"]
    formats = ["<f4", "<f4", "<f4"]
    if cloud.intensity is not None:
        names.append("intensity")
        formats.append("<f4")
    if cloud.labels is not None:
        names.append(LABEL_FIELD)
        formats.append("<i4")
    table = np.zeros(len(cloud), dtype=np.dtype({"names": names, "formats": formats}))
    table["x"], table["y"], table["z"] = cloud.xyz[:, 0], cloud.xyz[:, 1], cloud.xyz[:, 2]
    if cloud.intensity is not None:
        table["intensity"] = cloud.intensity
    if cloud.labels is not None:
        table[LABEL_FIELD] = cloud.labels
    kinds = " ".join("I" if f == "<i4" else "F" for f in formats)
    header = (
        "# .PCD v0.7 - Point Cloud Data file format\n"
        "VERSION 0.7\n"
        f"FIELDS {' '.join(names)}\n"
        f"SIZE {' '.join('4' for _ in names)}\n"
        f"TYPE {kinds}\n"
        f"COUNT {' '.join('1' for _ in names)}\n"
        f"WIDTH {len(cloud)}\n"
        "HEIGHT 1\n"
        "VIEWPOINT 0 0 0 1 0 0 0\n"
        f"POINTS {len(cloud)}\n"
        f"DATA {encoding}\n"
    ).encode("ascii")
    if encoding == "binary":
        return header + table.tobytes()
    text = io.StringIO()
    row_format = " ".join("%d" if f == "<i4" else "%.9g" for f in formats)
    np.savetxt(text, np.column_stack([table[n].astype(np.float64) for n in names]), fmt=row_format)
    return header + text.getvalue().encode("ascii")
