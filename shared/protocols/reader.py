"""Reading any supported telemetry file into normalized samples, with the problems found on the way."""

from __future__ import annotations

import logging
import os
import tempfile
from collections.abc import Callable, Iterable, Iterator
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

from shared.contracts.telemetry import Telemetry
from shared.protocols.dataflash import read_dataflash
from shared.protocols.detect import SNIFF_BYTES, TelemetryFormat, detect_format
from shared.protocols.dji_srt import parse_srt
from shared.protocols.dji_telemetry import srt_to_telemetry
from shared.protocols.errors import Problem, collapse
from shared.protocols.gc_pause import gc_paused
from shared.protocols.jsonl import parse_jsonl
from shared.protocols.klv_stream import KlvStreamReader
from shared.protocols.klv_telemetry import KlvTelemetryDecoder
from shared.protocols.mavlink_decode import MavlinkTelemetryDecoder
from shared.protocols.mpegts import TsKlvDemuxer
from shared.protocols.sample import asset_name, validate_samples
from shared.protocols.ulog import read_ulog

logger = logging.getLogger(__name__)

CHUNK = 1 << 20
LOG_READERS: dict[str, Callable[[str | os.PathLike[str], str], tuple[list[Telemetry], list[Problem]]]] = {
    "dataflash": read_dataflash,
    "ulog": read_ulog,
}
"""Onboard-log formats, read from a file by their libraries (DFReader, pyulog) rather than from chunks."""


def _read_tlog(chunks: Iterable[bytes], asset: str) -> tuple[list[Telemetry], list[Problem]]:
    decoder = MavlinkTelemetryDecoder(asset)
    rows = [row for chunk in chunks for row in decoder.tlog_rows(chunk)]
    decoder.finish()
    samples, refused = validate_samples([f for _, f in rows], [(offset, None) for offset, _ in rows], "mavlink")
    return samples, decoder.problems + refused


class _KlvRows:
    """Sample fields of KLV packets, validated together at the end (see ``validate_samples``)."""

    def __init__(self, asset: str) -> None:
        self.decoder = KlvTelemetryDecoder(asset)
        self.rows: list[dict[str, Any]] = []
        self.places: list[tuple[int | None, int | None]] = []

    def push(self, values: dict[str, Any], offset: int) -> None:
        fields = self.decoder.fields_of_values(values, offset=offset)
        if fields is not None:
            self.rows.append(fields)
            self.places.append((offset, None))

    def samples(self) -> tuple[list[Telemetry], list[Problem]]:
        samples, refused = validate_samples(self.rows, self.places, "klv")
        return samples, self.decoder.problems + refused


def _read_klv(chunks: Iterable[bytes], asset: str) -> tuple[list[Telemetry], list[Problem]]:
    reader = KlvStreamReader()
    rows = _KlvRows(asset)
    for chunk in chunks:
        for offset, (values, _) in reader.feed_values(chunk):
            rows.push(values, offset)
    reader.finish()
    samples, problems = rows.samples()
    return samples, reader.problems + problems


def _read_mpegts(chunks: Iterable[bytes], asset: str) -> tuple[list[Telemetry], list[Problem]]:
    demuxer = TsKlvDemuxer()
    rows = _KlvRows(asset)
    problems: list[Problem] = []
    pid: int | None = None

    def units() -> Iterator[tuple[int, int, bytes]]:
        for chunk in chunks:
            yield from ((u.offset, u.pid, u.data) for u in demuxer.feed(chunk))
        yield from ((u.offset, u.pid, u.data) for u in demuxer.finish())

    for offset, unit_pid, data in units():
        if pid is None:
            pid = unit_pid
        if unit_pid != pid:
            problems.append(Problem(f"second KLV stream on PID {unit_pid} ignored", offset=offset, fmt="mpegts"))
            continue
        reader = KlvStreamReader()
        found = reader.feed_values(data)
        reader.finish()
        problems.extend(Problem(f"in the PES: {p.message}", offset=offset, fmt="klv") for p in reader.problems)
        for _, (values, _) in found:
            rows.push(values, offset)
    if demuxer.packets and not demuxer.klv_pids:
        problems.append(Problem("no KLV stream in the PMT (stream type 0x15 or 'KLVA')", offset=0, fmt="mpegts"))
    samples, more = rows.samples()
    return samples, demuxer.problems + problems + more


def _position(problem: Problem) -> int:
    return problem.line if problem.line is not None else (problem.offset or 0)


def read_telemetry_bytes(
    data: bytes,
    *,
    asset: str,
    fmt: TelemetryFormat | None = None,
    utc_offset: timedelta = timedelta(0),
    start_time: datetime | None = None,
) -> tuple[list[Telemetry], list[Problem]]:
    """Samples and problems of a whole telemetry file held in memory (see ``read_telemetry_file``)."""
    with gc_paused():
        return _read_bytes(data, asset, fmt, utc_offset, start_time)


def _read_bytes(
    data: bytes, asset: str, fmt: TelemetryFormat | None, utc_offset: timedelta, start_time: datetime | None
) -> tuple[list[Telemetry], list[Problem]]:
    detected = fmt or detect_format(data)
    if detected in LOG_READERS:
        with tempfile.NamedTemporaryFile(suffix=f".{detected}") as handle:
            handle.write(data)
            handle.flush()
            samples, problems = LOG_READERS[detected](handle.name, asset)
        return samples, collapse(sorted(problems, key=_position))
    return _read(detected, [data], asset, utc_offset, start_time)


def read_telemetry_file(
    path: str | os.PathLike[str],
    *,
    asset: str | None = None,
    fmt: TelemetryFormat | None = None,
    utc_offset: timedelta = timedelta(0),
    start_time: datetime | None = None,
) -> tuple[list[Telemetry], list[Problem]]:
    """Every readable sample of a telemetry file, and what was wrong with the rest.

    The format is detected from the content unless ``fmt`` is given; ``asset`` defaults to the file
    name. ``utc_offset`` is the zone of DJI SRT clock lines; ``start_time`` anchors SRT files without a
    clock. Problems are in file order, repeats folded. Raises ProtocolError when the format is not
    recognised and OSError when the file cannot be read. The cyclic garbage collector is paused meanwhile
    (``gc_paused``).
    """
    file_path = Path(path)
    name = asset or asset_name(file_path.stem)
    with gc_paused(), file_path.open("rb") as handle:
        head = handle.read(SNIFF_BYTES)
        detected = fmt or detect_format(head)
        if detected in LOG_READERS:
            samples, problems = LOG_READERS[detected](file_path, name)
            return samples, collapse(sorted(problems, key=_position))
        if detected in ("srt", "jsonl"):
            return _read(detected, [head + handle.read()], name, utc_offset, start_time)

        def chunks() -> Iterator[bytes]:
            yield head
            while chunk := handle.read(CHUNK):
                yield chunk

        return _read(detected, chunks(), name, utc_offset, start_time)


def _read(
    fmt: TelemetryFormat,
    chunks: Iterable[bytes],
    asset: str,
    utc_offset: timedelta,
    start_time: datetime | None,
) -> tuple[list[Telemetry], list[Problem]]:
    if fmt == "tlog":
        samples, problems = _read_tlog(chunks, asset)
    elif fmt == "klv":
        samples, problems = _read_klv(chunks, asset)
    elif fmt == "mpegts":
        samples, problems = _read_mpegts(chunks, asset)
    elif fmt == "srt":
        records, problems = parse_srt(b"".join(chunks))
        samples, more = srt_to_telemetry(records, asset, utc_offset=utc_offset, start_time=start_time)
        problems = problems + more
    else:
        samples, problems = parse_jsonl(b"".join(chunks))
    logger.debug("%s: %d samples, %d problems", fmt, len(samples), len(problems))
    return samples, collapse(sorted(problems, key=_position))
