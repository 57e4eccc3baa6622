"""Reading any supported telemetry file into normalized samples, with the problems found on the way."""

from __future__ import annotations

import logging
import os
from collections.abc import Iterable, Iterator
from datetime import datetime, timedelta
from pathlib import Path

from shared.contracts.telemetry import Telemetry
from shared.protocols.detect import SNIFF_BYTES, TelemetryFormat, detect_format
from shared.protocols.dji_srt import parse_srt
from shared.protocols.dji_telemetry import srt_to_telemetry
from shared.protocols.errors import Problem, collapse
from shared.protocols.jsonl import parse_jsonl
from shared.protocols.klv_stream import KlvStreamReader
from shared.protocols.klv_telemetry import KlvTelemetryDecoder
from shared.protocols.mavlink_decode import MavlinkTelemetryDecoder
from shared.protocols.mpegts import TsKlvDemuxer
from shared.protocols.sample import asset_name

logger = logging.getLogger(__name__)

CHUNK = 1 << 20


def _read_tlog(chunks: Iterable[bytes], asset: str) -> tuple[list[Telemetry], list[Problem]]:
    decoder = MavlinkTelemetryDecoder(asset)
    samples = [s for chunk in chunks for s in decoder.feed_tlog(chunk)]
    decoder.finish()
    return samples, decoder.problems


def _read_klv(chunks: Iterable[bytes], asset: str) -> tuple[list[Telemetry], list[Problem]]:
    reader = KlvStreamReader()
    decoder = KlvTelemetryDecoder(asset)
    samples: list[Telemetry] = []
    for chunk in chunks:
        for offset, ls in reader.feed(chunk):
            sample = decoder.push(ls, offset=offset)
            if sample is not None:
                samples.append(sample)
    reader.finish()
    return samples, reader.problems + decoder.problems


def _read_mpegts(chunks: Iterable[bytes], asset: str) -> tuple[list[Telemetry], list[Problem]]:
    demuxer = TsKlvDemuxer()
    decoder = KlvTelemetryDecoder(asset)
    samples: list[Telemetry] = []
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
        found = reader.feed(data)
        reader.finish()
        problems.extend(Problem(f"in the PES: {p.message}", offset=offset, fmt="klv") for p in reader.problems)
        for _, ls in found:
            sample = decoder.push(ls, offset=offset)
            if sample is not None:
                samples.append(sample)
    if demuxer.packets and not demuxer.klv_pids:
        problems.append(Problem("no KLV stream in the PMT (stream type 0x15 or 'KLVA')", offset=0, fmt="mpegts"))
    return samples, demuxer.problems + problems + decoder.problems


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
    return _read(fmt or detect_format(data), [data], asset, utc_offset, start_time)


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
    recognised and OSError when the file cannot be read.
    """
    file_path = Path(path)
    name = asset or asset_name(file_path.stem)
    with file_path.open("rb") as handle:
        head = handle.read(SNIFF_BYTES)
        detected = fmt or detect_format(head)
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
