"""ArduPilot DataFlash (.BIN) onboard logs to normalized samples, through pymavlink's DFReader.

A log starts with the FMT message ``A3 95 80 80`` and describes its own message types. DFReader opens it,
parses the FMT definitions and indexes where every message starts; the columns of the few types read here
are then unpacked in one go from those offsets with the formats DFReader parsed (DFReader's per-message
objects cost about 0.25 ms each, some minutes for an hour-long log). Read: GPS (instance 0, a 3D fix or
better: position MSL, ground speed and course, vertical speed, GPS week and milliseconds, hence UTC), ATT
(roll, pitch, yaw) and MNT (mount roll and pitch from the horizon, yaw in the earth frame, or relative to
the vehicle's heading where only that is logged). All share the autopilot's ``TimeUS`` boot clock; see
:mod:`shared.protocols.flightlog` for how they are paired. Bytes between messages that belong to none, and
a message cut short at the end, are damage.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import re
from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray
from pymavlink import DFReader

from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.protocols.errors import Problem, ProtocolError, note
from shared.protocols.flightlog import Angles, Fixes, assemble, gps_to_utc_us, utc_offset_us

logger = logging.getLogger(__name__)

FMT_HEAD = b"\xa3\x95\x80"
"""Every DataFlash log starts with an FMT message (type 0x80), usually FMT's own definition: A3 95 80 80."""
HEADER_LEN = 3
FAST_INDEX_ENV = "PYMAVLINK_FAST_INDEX"
GPS_3D_FIX = 3
TYPES = ["GPS", "ATT", "MNT"]
"""The message types read."""
_NUMPY = {
    "b": "i1",
    "B": "u1",
    "h": "<i2",
    "H": "<u2",
    "i": "<i4",
    "I": "<u4",
    "q": "<i8",
    "Q": "<u8",
    "f": "<f4",
    "d": "<f8",
    "e": "<f2",
}
_STRUCT_ITEM = re.compile(r"(\d*)([a-zA-Z])")
FloatArray = NDArray[np.float64]


class _Table:
    """The columns of every message of one type, unpacked from DFReader's offsets with its format."""

    def __init__(self, reader: DFReader.DFReader_binary | None, data: NDArray[np.uint8], name: str) -> None:
        self.name = name
        self.count = 0
        self._columns: dict[str, FloatArray] = {}
        type_id = None if reader is None else reader.name_to_id.get(name)
        if reader is None or type_id is None:
            return
        fmt = reader.formats[type_id]
        offsets = np.asarray(reader.offsets[type_id], dtype=np.int64)
        offsets = offsets[offsets + fmt.len <= data.size]
        try:
            self._unpack(data, offsets, fmt)
        except (KeyError, ValueError, TypeError, IndexError) as exc:
            raise ProtocolError(f"{name}: unusable format {fmt.format!r}: {exc}", fmt="dataflash") from exc
        if not (self.has("TimeUS") or self.has("TimeMS")):
            raise ProtocolError(f"{name}: format {fmt.format!r} has no TimeUS or TimeMS column", fmt="dataflash")

    def _unpack(self, data: NDArray[np.uint8], offsets: NDArray[np.int64], fmt: DFReader.DFFormat) -> None:
        body = fmt.len - HEADER_LEN
        dtype = _dtype(fmt.msg_struct, fmt.columns)
        if dtype.itemsize != body:
            raise ValueError(f"its fields fill {dtype.itemsize} of its {body} bytes")
        rows = data[offsets[:, None] + HEADER_LEN + np.arange(body)]
        records = np.ascontiguousarray(rows).view(dtype).reshape(-1)
        self.count = records.size
        for column, mult in zip(fmt.columns, fmt.msg_mults, strict=False):
            if records.dtype[column].kind not in "iuf":
                continue
            values = records[column].astype(np.float64)
            if mult is not None and 0.0 < mult < 1.0:
                values = values / round(1.0 / mult)  # as DFReader does, dividing for accuracy
            elif mult is not None:
                values = values * mult
            self._columns[column] = values

    @classmethod
    def empty(cls, name: str) -> _Table:
        """A table of no message."""
        return cls(None, np.zeros(0, dtype=np.uint8), name)

    def __len__(self) -> int:
        return self.count

    def column(self, name: str) -> FloatArray:
        """One column (NaN where this log's format lacks it)."""
        found = self._columns.get(name)
        return found if found is not None else np.full(self.count, np.nan)

    def has(self, name: str) -> bool:
        """Whether the log's format of this type has the column."""
        return name in self._columns

    def time_us(self) -> FloatArray:
        """``TimeUS``, or ``TimeMS`` in microseconds in old logs."""
        return self.column("TimeUS") if self.has("TimeUS") else self.column("TimeMS") * 1000.0

    def first_instance(self) -> NDArray[np.bool_]:
        """Rows of instance 0 (GPS and MNT carry ``I`` when there are several)."""
        return self.column("I") == 0 if self.has("I") else np.ones(self.count, dtype=bool)


def _dtype(msg_struct: str, columns: list[str]) -> np.dtype:
    items = _STRUCT_ITEM.findall(msg_struct.lstrip("<"))
    fields = []
    for (count, code), column in zip(items, columns, strict=True):
        if code == "s":
            fields.append((column, f"S{count}"))
        else:
            fields.append((column, _NUMPY[code]))
    return np.dtype(fields)


def _fixes(gps: _Table, problems: list[Problem]) -> Fixes | None:
    if not len(gps):
        problems.append(note("no GPS message in the log", fmt="dataflash"))
        return None
    first = gps.first_instance()
    good = first & (gps.column("Status") >= GPS_3D_FIX)
    if (first & ~good).any():
        problems.append(note(f"{int((first & ~good).sum())} GPS messages without a 3D fix; no sample", fmt="dataflash"))
    if not (gps.has("GWk") and gps.has("GMS")):
        problems.append(note("GPS messages without GWk and GMS (ArduPilot before 3.3?); no sample", fmt="dataflash"))
        return None
    boot = gps.time_us()[good].astype(np.int64)
    utc = gps_to_utc_us(gps.column("GWk")[good].astype(np.int64), gps.column("GMS")[good].astype(np.int64))
    offset = utc_offset_us(boot, utc)
    speed, course = gps.column("Spd")[good], np.radians(gps.column("GCrs")[good])
    return Fixes(
        boot_us=boot if offset is None else utc - offset,
        utc_us=utc,
        lat=gps.column("Lat")[good],
        lon=gps.column("Lng")[good],
        alt_m=gps.column("Alt")[good],
        vn=speed * np.cos(course),
        ve=speed * np.sin(course),
        vd=gps.column("VZ")[good],
    )


def _attitude(att: _Table) -> Angles | None:
    if not len(att):
        return None
    return Angles(att.time_us().astype(np.int64), att.column("Yaw"), att.column("Pitch"), att.column("Roll"))


def _mount(mnt: _Table) -> Angles | None:
    if not len(mnt):
        return None
    first = mnt.first_instance()
    yaw_e, yaw_b = mnt.column("YawE")[first], mnt.column("YawB")[first]
    relative = ~np.isfinite(yaw_e)
    return Angles(
        t_us=mnt.time_us()[first].astype(np.int64),
        yaw=np.where(relative, yaw_b, yaw_e),
        pitch=mnt.column("Pitch")[first],
        roll=mnt.column("Roll")[first],
        yaw_relative=relative,
    )


def _gaps(reader: DFReader.DFReader_binary, size: int) -> list[Problem]:
    """Bytes no message covers (damage), and a last message cut short."""
    starts, ends = [], []
    for type_id, offsets in enumerate(reader.offsets):
        if len(offsets) and type_id in reader.formats:
            o = np.asarray(offsets, dtype=np.int64)
            starts.append(o)
            ends.append(o + reader.formats[type_id].len)
    if not starts:
        return [Problem("no message in the log", offset=0, fmt="dataflash")]
    start, end = np.concatenate(starts), np.concatenate(ends)
    order = np.argsort(start, kind="stable")
    start, end = start[order], end[order]
    problems = []
    covered = np.maximum.accumulate(end)
    gap_at = np.flatnonzero(start[1:] > covered[:-1])
    problems += [
        Problem(
            f"skipped {int(start[i + 1] - covered[i])} bytes that are no message",
            offset=int(covered[i]),
            fmt="dataflash",
        )
        for i in gap_at
    ]
    if start[0] > 0:
        problems.insert(0, Problem(f"skipped {int(start[0])} bytes that are no message", offset=0, fmt="dataflash"))
    if covered[-1] > size:
        problems.append(Problem("last message cut short", offset=int(start[-1]), fmt="dataflash"))
    elif covered[-1] < size:
        problems.append(
            Problem(f"skipped {size - int(covered[-1])} bytes at the end", offset=int(covered[-1]), fmt="dataflash")
        )
    return problems


@contextlib.contextmanager
def python_indexer() -> Iterator[None]:
    """DFReader's Python indexer: it reports damage with print(), which is captured; the compiled one writes
    to the process's standard output directly (into ``inus telemetry``'s JSON lines). About 30 ms per MB."""
    before = os.environ.get(FAST_INDEX_ENV)
    os.environ[FAST_INDEX_ENV] = "0"
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(FAST_INDEX_ENV, None)
        else:
            os.environ[FAST_INDEX_ENV] = before


def read_dataflash(path: str | os.PathLike[str], asset: str) -> tuple[list[Telemetry], list[Problem]]:
    """Samples and problems of a DataFlash log file (a file that is none is one damage problem, no sample)."""
    try:
        return _read(path, asset)
    except ProtocolError as exc:
        return [], [exc.to_problem()]


def _open(path: str | os.PathLike[str]) -> DFReader.DFReader_binary:
    with open(path, "rb") as handle:
        if handle.read(len(FMT_HEAD)) != FMT_HEAD:
            raise ProtocolError(
                "not a DataFlash log (it does not start with an FMT message)", offset=0, fmt="dataflash"
            )
    printed = io.StringIO()
    with python_indexer(), contextlib.redirect_stdout(printed), contextlib.redirect_stderr(printed):
        try:
            return DFReader.DFReader_binary(os.fspath(path))
        except Exception as exc:  # DFReader raises bare Exceptions on odd formats; none may escape a reader
            raise ProtocolError(f"unreadable DataFlash log: {exc!r}", offset=0, fmt="dataflash") from exc


def _read(path: str | os.PathLike[str], asset: str) -> tuple[list[Telemetry], list[Problem]]:
    reader = _open(path)
    problems: list[Problem] = []
    try:
        data = np.frombuffer(bytes(reader.data_map), dtype=np.uint8)  # a copy: the map can close
        problems += _gaps(reader, data.size)
        tables = {}
        for name in TYPES:
            try:
                tables[name] = _Table(reader, data, name)
            except ProtocolError as exc:
                problems.append(exc.to_problem())
                tables[name] = _Table.empty(name)
    finally:
        reader.close()
    fixes = _fixes(tables["GPS"], problems)
    if fixes is None:
        return [], problems
    attitude, mount = _attitude(tables["ATT"]), _mount(tables["MNT"])
    samples, more = assemble(asset, TelemetrySource.DATAFLASH, "dataflash", fixes, attitude, mount)
    return samples, problems + more
