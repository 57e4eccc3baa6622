"""MAVLink framing: packing messages, cutting byte streams into frames, and the .tlog record format.

A .tlog is a sequence of records, each an 8-byte big-endian timestamp (microseconds since 1970, the
logging station's clock when it received the message) followed by one MAVLink 1 or 2 frame.
"""

from __future__ import annotations

import logging
import struct
from collections.abc import Callable
from typing import BinaryIO

from pymavlink.dialects.v20 import common as mavlink2

from shared.protocols.errors import Problem

logger = logging.getLogger(__name__)

MAGIC_V1 = 0xFE
MAGIC_V2 = 0xFD
HEADER_V1 = 6
HEADER_V2 = 10
CRC_LEN = 2
SIGNATURE_LEN = 13
_TLOG_STAMP = struct.Struct(">Q")
TLOG_STAMP_LEN = _TLOG_STAMP.size
TLOG_MIN_US = 946_684_800_000_000
"""2000-01-01: an earlier tlog time stamp is taken as corruption."""
TLOG_MAX_US = 4_102_444_800_000_000
"""2100-01-01."""


def frame_length(buf: bytes | bytearray, pos: int) -> int | None:
    """Length of the frame whose magic byte is at ``pos``; None if its header is not all there yet."""
    if len(buf) - pos < 3:
        return None
    if buf[pos] == MAGIC_V2:
        signed = bool(buf[pos + 2] & mavlink2.MAVLINK_IFLAG_SIGNED)
        return HEADER_V2 + buf[pos + 1] + CRC_LEN + (SIGNATURE_LEN if signed else 0)
    return HEADER_V1 + buf[pos + 1] + CRC_LEN


def message_id(frame: bytes) -> int:
    """The message id in a frame's header (24-bit little-endian in MAVLink 2, one byte in MAVLink 1); -1 if cut."""
    if frame[:1] == b"\xfd":
        return int.from_bytes(frame[7:10], "little") if len(frame) >= HEADER_V2 else -1
    return frame[5] if len(frame) >= HEADER_V1 else -1


def tlog_record(frame: bytes, time_us: int) -> bytes:
    """One .tlog record: the time stamp, then the frame."""
    return _TLOG_STAMP.pack(time_us) + frame


class TlogWriter:
    """Writes (time, frame) records to a binary file object."""

    def __init__(self, out: BinaryIO) -> None:
        self._out = out
        self.records = 0

    def write(self, frame: bytes, time_us: int) -> None:
        """Append one record."""
        self._out.write(tlog_record(frame, time_us))
        self.records += 1


class MavlinkPacker:
    """Packs pymavlink messages into MAVLink 2 frames with one sequence counter per component."""

    def __init__(self, system_id: int) -> None:
        self.system_id = system_id
        self._links: dict[int, mavlink2.MAVLink] = {}

    def pack(self, component_id: int, build: Callable[[mavlink2.MAVLink], mavlink2.MAVLink_message]) -> bytes:
        """Frame bytes of the message ``build`` makes with this component's link."""
        link = self._links.get(component_id)
        if link is None:
            link = self._links[component_id] = mavlink2.MAVLink(None, self.system_id, component_id)
        frame = bytes(build(link).pack(link))
        link.seq = (link.seq + 1) % 256
        return frame


def datagram_messages(data: bytes) -> list[mavlink2.MAVLink_message]:
    """The MAVLink messages of one datagram, parsed on their own (a damaged datagram cannot spoil the next)."""
    parser = mavlink2.MAVLink(None)
    parser.robust_parsing = True
    return parser.parse_buffer(data) or []


class FrameSplitter:
    """Cuts a raw MAVLink byte stream (UDP datagrams, serial bytes) into frames; skips what is not."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self._base = 0
        self.problems: list[Problem] = []

    def feed(self, data: bytes) -> list[tuple[int, bytes]]:
        """(stream offset, frame) of each frame completed by ``data``."""
        self._buf.extend(data)
        buf = self._buf
        out: list[tuple[int, bytes]] = []
        pos = 0
        while pos < len(buf):
            if buf[pos] not in (MAGIC_V1, MAGIC_V2):
                start = pos
                while pos < len(buf) and buf[pos] not in (MAGIC_V1, MAGIC_V2):
                    pos += 1
                self._skipped(start, pos)
                continue
            length = frame_length(buf, pos)
            if length is None or pos + length > len(buf):
                break
            out.append((self._base + pos, bytes(buf[pos : pos + length])))
            pos += length
        del buf[:pos]
        self._base += pos
        return out

    def finish(self) -> None:
        """Report a frame cut short at the end of the stream."""
        if self._buf:
            self.problems.append(
                Problem(f"truncated frame at the end ({len(self._buf)} bytes)", offset=self._base, fmt="mavlink")
            )
        self._base += len(self._buf)
        self._buf.clear()

    def _skipped(self, start: int, stop: int) -> None:
        self.problems.append(
            Problem(f"skipped {stop - start} bytes that are not MAVLink", offset=self._base + start, fmt="mavlink")
        )


def plausible_tlog_record(buf: bytes | bytearray, pos: int) -> bool:
    """Whether a record could start at ``pos``: a time stamp in 2000-2100 then a MAVLink magic byte."""
    if len(buf) - pos < TLOG_STAMP_LEN + 1:
        return False
    (stamp,) = _TLOG_STAMP.unpack_from(buf, pos)
    return TLOG_MIN_US <= stamp <= TLOG_MAX_US and buf[pos + TLOG_STAMP_LEN] in (MAGIC_V1, MAGIC_V2)


class TlogSplitter:
    """Cuts .tlog bytes into (offset, time stamp in us, frame) records; resynchronises on damage."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self._base = 0
        self.problems: list[Problem] = []

    def feed(self, data: bytes) -> list[tuple[int, int, bytes]]:
        """Records completed by ``data``."""
        self._buf.extend(data)
        buf = self._buf
        out: list[tuple[int, int, bytes]] = []
        pos = 0
        while len(buf) - pos >= TLOG_STAMP_LEN + 3:
            if not plausible_tlog_record(buf, pos):
                nxt = self.next_record(pos + 1)
                self.problems.append(
                    Problem(f"not a tlog record; skipped {nxt - pos} bytes", offset=self._base + pos, fmt="tlog")
                )
                pos = nxt
                continue
            length = frame_length(buf, pos + TLOG_STAMP_LEN)
            assert length is not None
            end = pos + TLOG_STAMP_LEN + length
            if end > len(buf):
                break
            (stamp,) = _TLOG_STAMP.unpack_from(buf, pos)
            out.append((self._base + pos, stamp, bytes(buf[pos + TLOG_STAMP_LEN : end])))
            pos = end
        del buf[:pos]
        self._base += pos
        return out

    def next_record(self, start: int) -> int:
        """The next position at or after ``start`` where a record could begin (or the tail to keep)."""
        buf = self._buf
        for pos in range(start, len(buf) - TLOG_STAMP_LEN):
            if plausible_tlog_record(buf, pos):
                return pos
        return max(start, len(buf) - TLOG_STAMP_LEN)

    def finish(self) -> None:
        """Report a record cut short at the end of the file."""
        if self._buf:
            self.problems.append(
                Problem(f"truncated record at the end ({len(self._buf)} bytes)", offset=self._base, fmt="tlog")
            )
        self._base += len(self._buf)
        self._buf.clear()
