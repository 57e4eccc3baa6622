"""MPEG-TS reading for KLV: 188/192-byte packets, PAT/PMT, PES reassembly of the KLV metadata stream."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass, field

from shared.protocols.errors import Problem
from shared.protocols.klv import UL_PREFIX

logger = logging.getLogger(__name__)

TS_PACKET = 188
SYNC = 0x47
PAT_PID = 0
NULL_PID = 0x1FFF
STREAM_TYPE_PRIVATE_PES = 0x06
STREAM_TYPE_METADATA_PES = 0x15
KLVA = b"KLVA"
AU_CELL_HEADER = 5
_NO_PES_HEADER_IDS = {0xBC, 0xBE, 0xBF, 0xF0, 0xF1, 0xF2, 0xF8, 0xFF}


def _crc_table() -> list[int]:
    table = []
    for byte in range(256):
        crc = byte << 24
        for _ in range(8):
            crc = ((crc << 1) ^ 0x04C11DB7) if crc & 0x80000000 else crc << 1
        table.append(crc & 0xFFFFFFFF)
    return table


_CRC_TABLE = _crc_table()


def crc32_mpeg2(data: bytes) -> int:
    """CRC-32/MPEG-2 of PSI sections (polynomial 0x04C11DB7, initial 0xFFFFFFFF, no reflection)."""
    crc = 0xFFFFFFFF
    for byte in data:
        crc = ((crc << 8) & 0xFFFFFFFF) ^ _CRC_TABLE[((crc >> 24) ^ byte) & 0xFF]
    return crc


def iter_descriptors(data: bytes) -> Iterator[tuple[int, bytes]]:
    """(tag, body) of each descriptor in a descriptor loop; stops at a cut-short one."""
    pos = 0
    while pos + 2 <= len(data):
        tag, length = data[pos], data[pos + 1]
        if pos + 2 + length > len(data):
            return
        yield tag, bytes(data[pos + 2 : pos + 2 + length])
        pos += 2 + length


def is_klv_stream(stream_type: int, descriptors: bytes) -> bool:
    """Whether a PMT entry is a KLV metadata stream ("KLVA" registration or metadata descriptor)."""
    bodies = [body for _, body in iter_descriptors(descriptors)]
    if any(KLVA in body for body in bodies):
        return stream_type in (STREAM_TYPE_PRIVATE_PES, STREAM_TYPE_METADATA_PES)
    return stream_type == STREAM_TYPE_METADATA_PES and not bodies


def unwrap_au_cells(data: bytes) -> bytes | None:
    """KLV bytes of a synchronous-metadata PES payload made of AU cells (5-byte headers), or None."""
    out = bytearray()
    pos = 0
    while pos + AU_CELL_HEADER <= len(data):
        length = (data[pos + 3] << 8) | data[pos + 4]
        end = pos + AU_CELL_HEADER + length
        if end > len(data):
            return None
        out += data[pos + AU_CELL_HEADER : end]
        pos = end
    return bytes(out) if pos == len(data) else None


@dataclass(frozen=True, slots=True)
class KlvUnit:
    """The KLV bytes of one PES packet, with where its first TS packet starts and its PTS (90 kHz)."""

    offset: int
    pid: int
    pts: int | None
    data: bytes


@dataclass(slots=True)
class _Pes:
    offset: int
    buf: bytearray = field(default_factory=bytearray)


class TsKlvDemuxer:
    """Feed transport-stream bytes in any chunking; get the KLV payloads of every KLV stream."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self._base = 0
        self._size: int | None = None
        self._prefix = 0
        self._pmt_pids: set[int] = set()
        self._klv_pids: dict[int, int] = {}
        self._sections: dict[int, bytearray] = {}
        self._pes: dict[int, _Pes] = {}
        self._cc: dict[int, int] = {}
        self.problems: list[Problem] = []
        self.packets = 0

    @property
    def klv_pids(self) -> dict[int, int]:
        """PID -> stream type of the KLV streams found in the PMTs so far."""
        return dict(self._klv_pids)

    def feed(self, data: bytes) -> list[KlvUnit]:
        """KLV units completed by ``data``."""
        self._buf.extend(data)
        out: list[KlvUnit] = []
        if self._size is None and not self._detect_size(final=False):
            return out
        self._drain(out, final=False)
        return out

    def finish(self) -> list[KlvUnit]:
        """Units still open at the end of the stream (unbounded PES), and problems for cut-short ones."""
        out: list[KlvUnit] = []
        if self._size is None:
            self._detect_size(final=True)
        self._drain(out, final=True)
        if self._buf:
            self._problem(f"{len(self._buf)} trailing bytes do not make a whole TS packet", 0)
        for pid, pes in sorted(self._pes.items()):
            self._emit(pid, pes, out)
        self._pes.clear()
        return out

    def _detect_size(self, *, final: bool) -> bool:
        buf = self._buf
        for size, prefix in ((TS_PACKET, 0), (TS_PACKET + 4, 4)):
            if len(buf) > size + prefix and buf[prefix] == SYNC and buf[size + prefix] == SYNC:
                self._size, self._prefix = size, prefix
                return True
        if final or len(buf) > 4 * (TS_PACKET + 4):
            self._size, self._prefix = TS_PACKET, 0
            return True
        return False

    def _drain(self, out: list[KlvUnit], *, final: bool) -> None:
        assert self._size is not None
        size, prefix = self._size, self._prefix
        buf = self._buf
        pos = 0
        while len(buf) - pos >= size:
            if buf[pos + prefix] != SYNC:
                found = self._resync(pos, final=final)
                if found is None:
                    break
                self._problem(f"lost TS sync; skipped {found - pos} bytes", pos)
                pos = found
                continue
            self._packet(bytes(buf[pos + prefix : pos + size]), self._base + pos, out)
            pos += size
        del buf[:pos]
        self._base += pos

    def _resync(self, pos: int, *, final: bool) -> int | None:
        """Start of the next packet that looks synchronised; None to wait for the bytes that would tell."""
        assert self._size is not None
        size, prefix, buf = self._size, self._prefix, self._buf
        for i in range(pos + 1, len(buf) - prefix):
            if buf[i + prefix] != SYNC:
                continue
            following = i + size + prefix
            if following < len(buf):
                if buf[following] == SYNC:
                    return i
                continue
            return i if final else None
        return len(buf) - prefix

    def _packet(self, pkt: bytes, offset: int, out: list[KlvUnit]) -> None:
        self.packets += 1
        pid = ((pkt[1] & 0x1F) << 8) | pkt[2]
        if pid == NULL_PID:
            return
        if pkt[1] & 0x80:
            self._problem(f"TS packet on PID {pid} flags a transport error; dropped", offset, absolute=True)
            self._drop(pid)
            return
        pusi = bool(pkt[1] & 0x40)
        afc = (pkt[3] >> 4) & 0x3
        start = 4
        discontinuity = False
        if afc & 0x2:
            af_len = pkt[4]
            if 5 + af_len > len(pkt):
                self._problem(f"adaptation field longer than the packet on PID {pid}", offset, absolute=True)
                return
            discontinuity = af_len > 0 and bool(pkt[5] & 0x80)
            start = 5 + af_len
        if not afc & 0x1:
            return
        if not self._continuity(pid, pkt[3] & 0x0F, discontinuity, offset):
            return
        payload = pkt[start:]
        if pid == PAT_PID or pid in self._pmt_pids:
            self._psi(pid, payload, pusi, offset)
        elif pid in self._klv_pids:
            self._pes_payload(pid, payload, pusi, offset, out)

    def _continuity(self, pid: int, cc: int, discontinuity: bool, offset: int) -> bool:
        last = self._cc.get(pid)
        self._cc[pid] = cc
        if last is None or discontinuity or cc == (last + 1) % 16:
            return True
        if cc == last:
            return False
        if pid == PAT_PID or pid in self._pmt_pids or pid in self._klv_pids:
            self._problem(f"continuity error on PID {pid} (packet lost); partial data dropped", offset, absolute=True)
            self._drop(pid)
        return True

    def _drop(self, pid: int) -> None:
        self._sections.pop(pid, None)
        self._pes.pop(pid, None)

    def _psi(self, pid: int, payload: bytes, pusi: bool, offset: int) -> None:
        buf = self._sections.get(pid)
        if not payload:
            return
        if pusi:
            pointer = payload[0]
            if 1 + pointer > len(payload):
                self._problem(f"PSI pointer field beyond the packet on PID {pid}", offset, absolute=True)
                self._sections.pop(pid, None)
                return
            if buf is not None:
                buf += payload[1 : 1 + pointer]
                self._sections_in(pid, buf, offset)
            buf = bytearray(payload[1 + pointer :])
        elif buf is None:
            return
        else:
            buf += payload
        self._sections[pid] = buf
        self._sections_in(pid, buf, offset)

    def _sections_in(self, pid: int, buf: bytearray, offset: int) -> None:
        while len(buf) >= 3 and buf[0] != 0xFF:
            total = 3 + (((buf[1] & 0x0F) << 8) | buf[2])
            if len(buf) < total:
                return
            section = bytes(buf[:total])
            del buf[:total]
            if total < 12 or crc32_mpeg2(section[:-4]) != int.from_bytes(section[-4:], "big"):
                self._problem(f"PSI section on PID {pid} fails its CRC; ignored", offset, absolute=True)
                continue
            if pid == PAT_PID and section[0] == 0x00:
                self._pat(section)
            elif section[0] == 0x02:
                self._pmt(section)
        if buf and buf[0] == 0xFF:
            buf.clear()

    def _pat(self, section: bytes) -> None:
        for pos in range(8, len(section) - 4 - 3, 4):
            program = (section[pos] << 8) | section[pos + 1]
            pid = ((section[pos + 2] & 0x1F) << 8) | section[pos + 3]
            if program != 0:
                self._pmt_pids.add(pid)

    def _pmt(self, section: bytes) -> None:
        end = len(section) - 4
        info_len = ((section[10] & 0x0F) << 8) | section[11]
        pos = 12 + info_len
        while pos + 5 <= end:
            stream_type = section[pos]
            pid = ((section[pos + 1] & 0x1F) << 8) | section[pos + 2]
            es_len = ((section[pos + 3] & 0x0F) << 8) | section[pos + 4]
            descriptors = section[pos + 5 : min(end, pos + 5 + es_len)]
            if is_klv_stream(stream_type, descriptors) and pid not in self._klv_pids:
                logger.debug("KLV stream on PID %d (stream type 0x%02x)", pid, stream_type)
                self._klv_pids[pid] = stream_type
            pos += 5 + es_len

    def _pes_payload(self, pid: int, payload: bytes, pusi: bool, offset: int, out: list[KlvUnit]) -> None:
        pes = self._pes.get(pid)
        if pusi:
            if pes is not None:
                self._emit(pid, pes, out)
            pes = self._pes[pid] = _Pes(offset)
        elif pes is None:
            return
        pes.buf += payload
        if len(pes.buf) >= 6:
            length = (pes.buf[4] << 8) | pes.buf[5]
            if length and len(pes.buf) >= 6 + length:
                del self._pes[pid]
                self._emit(pid, pes, out)

    def _emit(self, pid: int, pes: _Pes, out: list[KlvUnit]) -> None:
        buf = pes.buf
        if len(buf) < 6 or buf[:3] != b"\x00\x00\x01":
            self._problem(f"PES on PID {pid} has no start code; dropped", pes.offset, absolute=True)
            return
        length = (buf[4] << 8) | buf[5]
        if length and len(buf) < 6 + length:
            self._problem(f"PES on PID {pid} cut short ({len(buf) - 6} of {length} bytes)", pes.offset, absolute=True)
            return
        end = 6 + length if length else len(buf)
        pts = None
        start = 6
        if buf[3] not in _NO_PES_HEADER_IDS:
            if end < 9 or buf[6] & 0xC0 != 0x80 or 9 + buf[8] > end:
                self._problem(f"malformed PES header on PID {pid}", pes.offset, absolute=True)
                return
            if buf[7] & 0x80 and buf[8] >= 5:
                b = buf[9:14]
                pts = ((b[0] >> 1) & 0x7) << 30 | b[1] << 22 | (b[2] >> 1) << 15 | b[3] << 7 | b[4] >> 1
            start = 9 + buf[8]
        data = bytes(buf[start:end])
        if self._klv_pids.get(pid) == STREAM_TYPE_METADATA_PES and data[:4] != UL_PREFIX:
            cells = unwrap_au_cells(data)
            if cells is None:
                self._problem(f"metadata AU cells on PID {pid} are malformed", pes.offset, absolute=True)
                return
            data = cells
        out.append(KlvUnit(pes.offset, pid, pts, data))

    def _problem(self, message: str, pos: int, absolute: bool = False) -> None:
        offset = pos if absolute else self._base + pos
        self.problems.append(Problem(message, offset=offset, fmt="mpegts"))
