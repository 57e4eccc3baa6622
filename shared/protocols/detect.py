"""Telling telemetry file formats apart from their first bytes."""

from __future__ import annotations

import logging
import re
from typing import Literal

from shared.protocols.dataflash import FMT_HEAD
from shared.protocols.errors import ProtocolError
from shared.protocols.klv import UL_PREFIX
from shared.protocols.mavlink_framing import MAGIC_V1, MAGIC_V2, TLOG_STAMP_LEN, frame_length, plausible_tlog_record
from shared.protocols.mpegts import SYNC, TS_PACKET
from shared.protocols.ulog import MAGIC as ULOG_MAGIC

logger = logging.getLogger(__name__)

TelemetryFormat = Literal["tlog", "dataflash", "ulog", "klv", "mpegts", "srt", "jsonl"]
SNIFF_BYTES = 4096
"""How many leading bytes ``detect_format`` wants (fewer work for small files)."""
_SRT_TIMING = re.compile(r"\d+:\d+:\d+[,.]\d+\s*-->")


def _is_mpegts(head: bytes) -> bool:
    for size, prefix in ((TS_PACKET, 0), (TS_PACKET + 4, 4)):
        if len(head) < size + prefix or head[prefix] != SYNC:
            continue
        syncs = range(prefix, len(head), size)
        if all(head[i] == SYNC for i in syncs):
            return True
    return False


def _is_tlog(head: bytes) -> bool:
    if not plausible_tlog_record(head, 0):
        return False
    length = frame_length(head, TLOG_STAMP_LEN)
    if length is None:
        return True
    following = TLOG_STAMP_LEN + length
    return len(head) < following + TLOG_STAMP_LEN + 1 or plausible_tlog_record(head, following)


def _text(head: bytes) -> str:
    if head[:2] in (b"\xff\xfe", b"\xfe\xff"):
        return head.decode("utf-16", errors="replace")
    return head.decode("utf-8-sig", errors="replace")


def detect_format(first_bytes: bytes) -> TelemetryFormat:
    """The format of a telemetry file from its first bytes (``SNIFF_BYTES`` of them, or the whole file).

    Raises ProtocolError when none fits.
    """
    head = bytes(first_bytes[:SNIFF_BYTES])
    if not head:
        raise ProtocolError("empty input; no telemetry format to detect", offset=0)
    if head.startswith(UL_PREFIX):
        return "klv"
    if head.startswith(ULOG_MAGIC):
        return "ulog"
    if head.startswith(FMT_HEAD):
        return "dataflash"
    if _is_mpegts(head):
        return "mpegts"
    if _is_tlog(head):
        return "tlog"
    text = _text(head).lstrip()
    if text.startswith("{"):
        return "jsonl"
    if _SRT_TIMING.search(text):
        return "srt"
    if head[0] == SYNC and len(head) < TS_PACKET:
        return "mpegts"
    if head[0] in (MAGIC_V1, MAGIC_V2):
        raise ProtocolError("raw MAVLink without tlog time stamps; record it as a .tlog", offset=0)
    raise ProtocolError(
        f"unrecognised telemetry format (starts with {head[:8].hex(' ')}); "
        "expected tlog, DataFlash .BIN, ULog, KLV, MPEG-TS, DJI SRT or JSON lines",
        offset=0,
    )
