"""A small MPEG-TS muxer carrying only KLV metadata PES packets (for the simulator and for tests)."""

from __future__ import annotations

import logging
from collections.abc import Iterable

from shared.protocols.mpegts import (
    KLVA,
    NULL_PID,
    PAT_PID,
    STREAM_TYPE_METADATA_PES,
    STREAM_TYPE_PRIVATE_PES,
    SYNC,
    TS_PACKET,
    crc32_mpeg2,
)

logger = logging.getLogger(__name__)

_PAYLOAD = TS_PACKET - 4
_METADATA_STREAM_ID = 0xFC
_PRIVATE_STREAM_1 = 0xBD


def _section(table_id: int, table_id_ext: int, body: bytes) -> bytes:
    length = 5 + len(body) + 4
    head = bytes([table_id, 0xB0 | (length >> 8), length & 0xFF]) + table_id_ext.to_bytes(2, "big")
    section = head + bytes([0xC1, 0x00, 0x00]) + body
    return section + crc32_mpeg2(section).to_bytes(4, "big")


def _pts_bytes(pts: int) -> bytes:
    pts &= (1 << 33) - 1
    return bytes(
        [
            0x21 | ((pts >> 29) & 0x0E),
            (pts >> 22) & 0xFF,
            0x01 | ((pts >> 14) & 0xFE),
            (pts >> 7) & 0xFF,
            0x01 | ((pts << 1) & 0xFE),
        ]
    )


class TsKlvMuxer:
    """Wraps KLV packets in PES packets on one PID of a one-program transport stream.

    ``synchronous`` picks the carriage: stream type 0x15 with a metadata descriptor, stream id 0xFC,
    PTS and AU cells (synchronous metadata); otherwise stream type 0x06 with a "KLVA" registration
    descriptor on private_stream_1 without PTS (asynchronous metadata).
    """

    def __init__(
        self, *, synchronous: bool = True, pmt_pid: int = 0x100, klv_pid: int = 0x101, tables_every: int = 10
    ) -> None:
        self.synchronous = synchronous
        self.pmt_pid = pmt_pid
        self.klv_pid = klv_pid
        self.tables_every = tables_every
        self._cc: dict[int, int] = {}
        self._sequence = 0
        self._units = 0

    def mux(self, packets: Iterable[tuple[int | None, bytes]]) -> bytes:
        """Transport-stream bytes for (PTS in 90 kHz ticks or None, KLV bytes) pairs, tables included."""
        out = bytearray()
        for pts, klv in packets:
            if self._units % self.tables_every == 0:
                out += self.tables()
            out += self._packetize(self.klv_pid, self._pes(pts, klv))
            self._units += 1
        return bytes(out)

    def tables(self) -> bytes:
        """One PAT and one PMT, as TS packets."""
        pat = _section(0x00, 1, (1).to_bytes(2, "big") + (0xE000 | self.pmt_pid).to_bytes(2, "big"))
        if self.synchronous:
            body = (0xFFFF).to_bytes(2, "big") + KLVA + b"\xff" + KLVA + b"\x00\x0f"
            descriptor, stream_type = bytes([0x26, len(body)]) + body, STREAM_TYPE_METADATA_PES
        else:
            descriptor, stream_type = bytes([0x05, 4]) + KLVA, STREAM_TYPE_PRIVATE_PES
        es = bytes([stream_type]) + (0xE000 | self.klv_pid).to_bytes(2, "big")
        es += (0xF000 | len(descriptor)).to_bytes(2, "big") + descriptor
        pmt_body = (0xE000 | NULL_PID).to_bytes(2, "big") + (0xF000).to_bytes(2, "big") + es
        pmt = _section(0x02, 1, pmt_body)
        return self._packetize(PAT_PID, b"\x00" + pat) + self._packetize(self.pmt_pid, b"\x00" + pmt)

    def _pes(self, pts: int | None, klv: bytes) -> bytes:
        header = bytes([0x84, 0x80, 5]) + _pts_bytes(pts) if pts is not None else bytes([0x84, 0x00, 0])
        if self.synchronous:
            payload = bytes([0, self._sequence, 0xDF]) + len(klv).to_bytes(2, "big") + klv
            self._sequence = (self._sequence + 1) % 256
            stream_id = _METADATA_STREAM_ID
        else:
            stream_id, payload = _PRIVATE_STREAM_1, klv
        length = len(header) + len(payload)
        if length > 0xFFFF:
            raise ValueError(f"KLV packet of {len(klv)} bytes does not fit one PES packet")
        return b"\x00\x00\x01" + bytes([stream_id]) + length.to_bytes(2, "big") + header + payload

    def _packetize(self, pid: int, data: bytes) -> bytes:
        out = bytearray()
        pos = 0
        first = True
        while first or pos < len(data):
            chunk = data[pos : pos + _PAYLOAD]
            pos += len(chunk)
            cc = (self._cc.get(pid, -1) + 1) & 0x0F
            self._cc[pid] = cc
            head = bytes([SYNC, (0x40 if first else 0) | (pid >> 8), pid & 0xFF])
            stuffing = _PAYLOAD - len(chunk)
            if stuffing == 0:
                out += head + bytes([0x10 | cc]) + chunk
            else:
                af = bytes([stuffing - 1]) + (b"\x00" + b"\xff" * (stuffing - 2) if stuffing > 1 else b"")
                out += head + bytes([0x30 | cc]) + af + chunk
            first = False
        return bytes(out)
