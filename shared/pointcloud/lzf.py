"""LZF decompression, as used by PCD ``DATA binary_compressed``."""

from __future__ import annotations

import logging

from shared.pointcloud.cloud import PointCloudError

logger = logging.getLogger(__name__)

_LITERAL_LIMIT = 32
_LONG_BACKREF = 7


def lzf_decompress(data: bytes, expected_size: int) -> bytes:
    """Decompress an LZF stream that must expand to exactly ``expected_size`` bytes."""
    out = bytearray()
    ip = 0
    n = len(data)
    while ip < n:
        ctrl = data[ip]
        ip += 1
        if ctrl < _LITERAL_LIMIT:
            run = ctrl + 1
            if ip + run > n:
                raise PointCloudError("corrupt LZF stream: literal run past the end of the data")
            out += data[ip : ip + run]
            ip += run
            continue
        length = ctrl >> 5
        if length == _LONG_BACKREF:
            if ip >= n:
                raise PointCloudError("corrupt LZF stream: truncated back-reference length")
            length += data[ip]
            ip += 1
        if ip >= n:
            raise PointCloudError("corrupt LZF stream: truncated back-reference offset")
        ref = len(out) - ((ctrl & 0x1F) << 8) - data[ip] - 1
        ip += 1
        length += 2
        if ref < 0:
            raise PointCloudError("corrupt LZF stream: back-reference before the start of the output")
        if ref + length <= len(out):
            out += out[ref : ref + length]
        else:
            for k in range(length):
                out.append(out[ref + k])
        if len(out) > expected_size:
            raise PointCloudError(f"corrupt LZF stream: expands past the declared {expected_size} bytes")
    if len(out) != expected_size:
        raise PointCloudError(f"corrupt LZF stream: expands to {len(out)} bytes, {expected_size} declared")
    return bytes(out)
