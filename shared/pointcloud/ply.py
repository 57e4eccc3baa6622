"""PLY (Stanford) format: the ``vertex`` element read from ascii or binary files, ascii/binary little endian written."""

from __future__ import annotations

import io
import logging
from dataclasses import dataclass
from typing import Literal

import numpy as np

from shared.pointcloud.cloud import INTENSITY_NAMES, LABEL_NAMES, PointCloud, PointCloudError, pick_field

logger = logging.getLogger(__name__)

_SCALARS = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}
_FORMATS = {"ascii": "", "binary_little_endian": "<", "binary_big_endian": ">"}
_END = b"end_header"
LABEL_PROPERTY = "obstacle_id"
"""Name of the per-vertex label property this writer emits."""


@dataclass(frozen=True)
class PlyElement:
    """One element of the header: its name, count, scalar properties and whether it has list properties."""

    name: str
    count: int
    properties: tuple[tuple[str, str], ...]
    has_list: bool


def is_ply(head: bytes) -> bool:
    """Whether ``head`` (the first bytes of a file) starts with the PLY magic line."""
    return head[:4] in (b"ply\n", b"ply\r")


def _parse_header(data: bytes) -> tuple[str, list[PlyElement], int]:
    if not is_ply(data[:4]):
        raise PointCloudError("not a PLY file: the first line is not 'ply'")
    end = data.find(_END)
    if end < 0:
        raise PointCloudError("PLY header has no end_header line")
    newline = data.find(b"\n", end)
    if newline < 0:
        raise PointCloudError("PLY header ends without a newline after end_header")
    try:
        lines = data[:end].decode("ascii").splitlines()[1:]
    except UnicodeDecodeError as exc:
        raise PointCloudError("PLY header is not ASCII") from exc
    fmt = ""
    elements: list[PlyElement] = []
    pending: tuple[str, int, list[tuple[str, str]], list[bool]] | None = None
    for line in (raw.strip() for raw in lines):
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format":
            if len(words) < 2 or words[1] not in _FORMATS:
                raise PointCloudError(f"unsupported PLY format line {line!r}")
            fmt = words[1]
        elif words[0] == "element":
            if pending:
                elements.append(PlyElement(pending[0], pending[1], tuple(pending[2]), any(pending[3])))
            pending = (words[1], _count(words), [], [])
        elif words[0] == "property":
            if pending is None:
                raise PointCloudError(f"PLY property before any element: {line!r}")
            _add_property(words, line, pending[2], pending[3])
        else:
            raise PointCloudError(f"unknown PLY header line {line!r}")
    if pending:
        elements.append(PlyElement(pending[0], pending[1], tuple(pending[2]), any(pending[3])))
    if not fmt:
        raise PointCloudError("PLY header has no format line")
    return fmt, elements, newline + 1


def _count(words: list[str]) -> int:
    try:
        count = int(words[2])
    except (IndexError, ValueError) as exc:
        raise PointCloudError(f"PLY element line without a count: {' '.join(words)!r}") from exc
    if count < 0:
        raise PointCloudError(f"PLY element {words[1]!r} has a negative count")
    return count


def _add_property(words: list[str], line: str, props: list[tuple[str, str]], lists: list[bool]) -> None:
    if len(words) >= 5 and words[1] == "list":
        if words[2] not in _SCALARS or words[3] not in _SCALARS:
            raise PointCloudError(f"unknown PLY type in {line!r}")
        lists.append(True)
        return
    if len(words) != 3 or words[1] not in _SCALARS:
        raise PointCloudError(f"unknown PLY property {line!r}")
    props.append((words[2], _SCALARS[words[1]]))


def decode_ply(data: bytes) -> PointCloud:
    """Decode the ``vertex`` element of a whole PLY file held in ``data``."""
    fmt, elements, offset = _parse_header(data)
    index = next((i for i, e in enumerate(elements) if e.name == "vertex"), None)
    if index is None:
        raise PointCloudError("PLY file has no vertex element")
    vertex = elements[index]
    if vertex.has_list:
        raise PointCloudError("PLY vertex element with list properties is not supported")
    before = elements[:index]
    if fmt == "ascii":
        table = _ascii_vertices(data[offset:], vertex, sum(e.count for e in before))
    else:
        for element in before:
            if element.has_list:
                raise PointCloudError(f"PLY binary element {element.name!r} with list properties precedes vertex")
            offset += element.count * _dtype(element, _FORMATS[fmt]).itemsize
        table = _binary_vertices(data[offset:], vertex, _FORMATS[fmt])
    return _to_cloud(table, vertex)


def _dtype(element: PlyElement, order: str) -> np.dtype:
    return np.dtype([(name, order + kind) for name, kind in element.properties])


def _binary_vertices(body: bytes, vertex: PlyElement, order: str) -> np.ndarray:
    dtype = _dtype(vertex, order)
    need = vertex.count * dtype.itemsize
    if len(body) < need:
        raise PointCloudError(f"PLY vertex data is truncated: {len(body)} bytes, {need} needed")
    return np.frombuffer(body, dtype=dtype, count=vertex.count)


def _ascii_vertices(body: bytes, vertex: PlyElement, skip: int) -> np.ndarray:
    lines = body.decode("ascii", errors="replace").splitlines()
    rows = [line for line in lines[skip : skip + vertex.count] if line.strip()]
    if len(rows) != vertex.count:
        raise PointCloudError(f"PLY declares {vertex.count} vertices, the ascii data has {len(rows)} rows")
    table = np.zeros(vertex.count, dtype=_dtype(vertex, ""))
    if vertex.count == 0:
        return table
    try:
        numbers = np.loadtxt(io.StringIO("\n".join(rows)), dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise PointCloudError(f"PLY ascii vertices are not numeric or rows differ in length: {exc}") from exc
    if numbers.shape[1] != len(vertex.properties):
        raise PointCloudError(
            f"PLY ascii vertex rows have {numbers.shape[1]} values, the header declares {len(vertex.properties)}"
        )
    for col, (name, _) in enumerate(vertex.properties):
        table[name] = numbers[:, col]
    return table


def _to_cloud(table: np.ndarray, vertex: PlyElement) -> PointCloud:
    names = [name for name, _ in vertex.properties]
    for axis in ("x", "y", "z"):
        if axis not in names:
            raise PointCloudError(f"PLY vertex has no property {axis!r} (properties: {' '.join(names)})")
    inten_name = pick_field(names, INTENSITY_NAMES)
    label_name = pick_field(names, LABEL_NAMES)
    return PointCloud.from_arrays(
        np.stack([table["x"], table["y"], table["z"]], axis=1),
        intensity=None if inten_name is None else table[inten_name],
        labels=None if label_name is None else table[label_name],
    )


def encode_ply(cloud: PointCloud, *, encoding: Literal["binary", "ascii"] = "binary") -> bytes:
    """Encode ``cloud`` as PLY (binary little endian unless ascii); labels go to ``obstacle_id`` (int)."""
    props = [("x", "f4", "float"), ("y", "f4", "float"), ("z", "f4", "float")]
    if cloud.intensity is not None:
        props.append(("intensity", "f4", "float"))
    if cloud.labels is not None:
        props.append((LABEL_PROPERTY, "i4", "int"))
    table = np.zeros(len(cloud), dtype=np.dtype([(name, "<" + kind) for name, kind, _ in props]))
    table["x"], table["y"], table["z"] = cloud.xyz[:, 0], cloud.xyz[:, 1], cloud.xyz[:, 2]
    if cloud.intensity is not None:
        table["intensity"] = cloud.intensity
    if cloud.labels is not None:
        table[LABEL_PROPERTY] = cloud.labels
    fmt = "binary_little_endian" if encoding == "binary" else "ascii"
    lines = ["ply", f"format {fmt} 1.0", "comment written by INUS", f"element vertex {len(cloud)}"]
    lines += [f"property {ply_type} {name}" for name, _, ply_type in props]
    header = ("\n".join([*lines, "end_header"]) + "\n").encode("ascii")
    if encoding == "binary":
        return header + table.tobytes()
    text = io.StringIO()
    row_format = " ".join("%d" if kind == "i4" else "%.9g" for _, kind, _ in props)
    np.savetxt(text, np.column_stack([table[name].astype(np.float64) for name, _, _ in props]), fmt=row_format)
    return header + text.getvalue().encode("ascii")
