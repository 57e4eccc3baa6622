"""Writing ArduPilot DataFlash (.BIN) logs: FMT definitions, then messages (for tests, the bench and the simulator).

A DataFlash log is a sequence of messages, each ``A3 95`` then a one-byte type and a packed little-endian
body; FMT messages (type 128, 89 bytes) define each type's name, format characters and column names, so
the log describes itself. The formats below are ArduPilot 4.x's for the messages the reader uses.
"""

from __future__ import annotations

import logging
import struct
from dataclasses import dataclass
from typing import BinaryIO

logger = logging.getLogger(__name__)

HEAD = b"\xa3\x95"
FMT_TYPE = 0x80
FMT_LENGTH = 89
FMT_COLUMNS = b"Type,Length,Name,Format,Columns"
_INTEGER = frozenset("bBhHiIqQ")
_STRUCT = {
    "b": ("b", None),
    "B": ("B", None),
    "h": ("h", None),
    "H": ("H", None),
    "i": ("i", None),
    "I": ("I", None),
    "f": ("f", None),
    "d": ("d", None),
    "n": ("4s", None),
    "N": ("16s", None),
    "Z": ("64s", None),
    "c": ("h", 100.0),
    "C": ("H", 100.0),
    "e": ("i", 100.0),
    "E": ("I", 100.0),
    "L": ("i", 1e7),
    "M": ("B", None),
    "q": ("q", None),
    "Q": ("Q", None),
}
"""Format character -> (struct code, scale from the value to the stored integer)."""

ARDUPILOT_FORMATS: dict[str, tuple[str, str]] = {
    "PARM": ("QNf", "TimeUS,Name,Value"),
    "MSG": ("QZ", "TimeUS,Message"),
    "GPS": ("QBBIHBcLLeffffB", "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,Yaw,U"),
    "ATT": ("QccccCCCCB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw,AEKF"),
    "MNT": ("QBffffffff", "TimeUS,I,DRoll,Roll,DPitch,Pitch,DYawB,YawB,DYawE,YawE"),
    "IMU": ("QBIffffffIIfBBHH", "TimeUS,I,GHz,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz2,AHz2"),
    "BARO": ("QBfffcfIffB", "TimeUS,I,Alt,AltAMSL,Press,Temp,CRt,SMS,Offset,GndTemp,H"),
}
"""Name -> (format characters, columns) of the ArduPilot 4.x messages written here."""


@dataclass(frozen=True, slots=True)
class _Type:
    number: int
    packer: struct.Struct
    scales: tuple[float | None, ...]
    integer: tuple[bool, ...]


class DataFlashWriter:
    """Writes a DataFlash log to a binary file object; each message type is defined (FMT) before first use."""

    def __init__(self, out: BinaryIO, formats: dict[str, tuple[str, str]] | None = None) -> None:
        self._out = out
        self._formats = dict(ARDUPILOT_FORMATS if formats is None else formats)
        self._types: dict[str, _Type] = {}
        self.messages = 0
        self._fmt = struct.Struct("<BB4s16s64s")
        self._out.write(HEAD + bytes([FMT_TYPE]) + self._fmt.pack(FMT_TYPE, FMT_LENGTH, b"FMT", b"BBnNZ", FMT_COLUMNS))

    def _define(self, name: str) -> _Type:
        fmt, columns = self._formats[name]
        codes = [_STRUCT[c] for c in fmt]
        packer = struct.Struct("<" + "".join(code for code, _ in codes))
        number = len(self._types) + 1
        if number >= FMT_TYPE:
            raise ValueError("too many message types for one log")
        body = self._fmt.pack(number, 3 + packer.size, name.encode(), fmt.encode(), columns.encode())
        self._out.write(HEAD + bytes([FMT_TYPE]) + body)
        kind = _Type(number, packer, tuple(scale for _, scale in codes), tuple(code in _INTEGER for code, _ in codes))
        self._types[name] = kind
        return kind

    def write(self, name: str, *values: float | int | str) -> None:
        """One message of type ``name`` with its column values in physical units (degrees, metres, ...)."""
        kind = self._types.get(name) or self._define(name)
        stored: list[bytes | int | float] = []
        for value, scale, integer in zip(values, kind.scales, kind.integer, strict=True):
            if isinstance(value, str):
                stored.append(value.encode())
            elif scale is not None:
                stored.append(round(value * scale))
            else:
                stored.append(int(value) if integer else value)
        self._out.write(HEAD + bytes([kind.number]) + kind.packer.pack(*stored))
        self.messages += 1
