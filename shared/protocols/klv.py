"""SMPTE 336 KLV building blocks: BER lengths, BER-OID tags, local-set items and the ST 0601 checksum."""

from __future__ import annotations

import logging

from shared.protocols.errors import ProtocolError, Truncated

logger = logging.getLogger(__name__)

UL_PREFIX = bytes.fromhex("060E2B34")
"""Every SMPTE universal label starts with these four bytes."""
KEY_LEN = 16
_VERSION_BYTE = 7
"""Index of the registry version byte, which SMPTE 336 says a receiver ignores when comparing keys."""
MAX_BER_LENGTH_BYTES = 8


def ber_length(n: int) -> bytes:
    """BER encoding of a length: short form below 128, long form (0x80 | byte count) otherwise."""
    if n < 0:
        raise ValueError(f"negative length {n}")
    if n < 0x80:
        return bytes([n])
    body = n.to_bytes((n.bit_length() + 7) // 8, "big")
    return bytes([0x80 | len(body)]) + body


def read_ber_length(data: bytes, pos: int, *, end: int | None = None) -> tuple[int, int]:
    """(length, position after it) of a BER length at ``pos``; raises ProtocolError if malformed."""
    stop = len(data) if end is None else end
    if pos >= stop:
        raise Truncated("truncated: length byte missing", offset=pos, fmt="klv")
    first = data[pos]
    if first < 0x80:
        return first, pos + 1
    count = first & 0x7F
    if count == 0 or count > MAX_BER_LENGTH_BYTES:
        raise ProtocolError(f"invalid BER length form 0x{first:02x}", offset=pos, fmt="klv")
    if pos + 1 + count > stop:
        raise Truncated("truncated: long-form length cut short", offset=pos, fmt="klv")
    return int.from_bytes(data[pos + 1 : pos + 1 + count], "big"), pos + 1 + count


def ber_oid(tag: int) -> bytes:
    """BER-OID encoding of a local-set tag (7 bits a byte, high bit set on all but the last)."""
    if tag < 0:
        raise ValueError(f"negative tag {tag}")
    out = [tag & 0x7F]
    tag >>= 7
    while tag:
        out.append(0x80 | (tag & 0x7F))
        tag >>= 7
    return bytes(reversed(out))


def read_ber_oid(data: bytes, pos: int, end: int) -> tuple[int, int]:
    """(tag, position after it) of a BER-OID tag at ``pos``; raises ProtocolError if cut short."""
    tag = 0
    for i in range(pos, min(end, pos + 4)):
        tag = (tag << 7) | (data[i] & 0x7F)
        if not data[i] & 0x80:
            return tag, i + 1
    raise ProtocolError("truncated or oversized BER-OID tag", offset=pos, fmt="klv")


def keys_match(candidate: bytes, key: bytes) -> bool:
    """Whether two 16-byte universal labels are the same, ignoring the registry version byte."""
    if len(candidate) != KEY_LEN or len(key) != KEY_LEN:
        return False
    return candidate[:_VERSION_BYTE] == key[:_VERSION_BYTE] and candidate[8:] == key[8:]


def bcc16(data: bytes) -> int:
    """ST 0601 checksum: 16-bit running sum of the bytes taken as big-endian 16-bit words."""
    total = sum(data[0::2]) << 8
    total += sum(data[1::2])
    return total & 0xFFFF


def encode_item(tag: int, value: bytes) -> bytes:
    """One tag-length-value item."""
    return ber_oid(tag) + ber_length(len(value)) + value
