"""DJI .SRT subtitle telemetry: cues to records, across the formats of DJI models and firmware.

Handled variants (field names as DJI writes them, typos included):
- legacy (Phantom 3/4, Mavic Pro): ``HOME(lon,lat) 2017.08.05 14:11:51`` / ``GPS(lon,lat,alt) BAROMETER:h``;
- bracketed (Mavic 2, Mini 2, Air 2S, Mavic 3, enterprise): ``[latitude: x] [longitude: y]``
  (or ``[longtitude : y]``), ``[rel_alt: a abs_alt: b]`` or ``[altitude: b]``, optionally
  ``[gb_yaw: y gb_pitch: p gb_roll: r]`` and ``[dzoom_ratio: n]``, after a ``FrameCnt`` line and a clock line;
- comma list (Mavic Mini): ``F/2.8, SS 320, ISO 100, EV 0, DZOOM 1.000, GPS (lon, lat, n), D 10m, H 30m, ...``.
Parsing never raises: unreadable parts become problems with line numbers.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass, field
from datetime import datetime

from shared.protocols.errors import Problem

logger = logging.getLogger(__name__)

_TIMING = re.compile(r"^(\d+):(\d+):(\d+)[,.](\d+)\s*-->\s*(\d+):(\d+):(\d+)[,.](\d+)\s*$")
_INDEX = re.compile(r"^\d+$")
_TAG = re.compile(r"<[^>]*>")
_BRACKET = re.compile(r"\[([^\[\]]*)\]")
_PAIR = re.compile(r"([A-Za-z_]+)\s*:\s*([^\s,\]]+)")
_NUM = r"([-+]?\d+(?:\.\d+)?)"
_GPS = re.compile(rf"\bGPS\s*\(\s*{_NUM}\s*,\s*{_NUM}\s*(?:,\s*{_NUM}\s*)?\)")
_HOME = re.compile(rf"\bHOME\s*\(\s*{_NUM}\s*,\s*{_NUM}\s*\)")
_CLOCK = re.compile(
    r"\b(\d{4})[-./](\d{1,2})[-./](\d{1,2})[ T]+(\d{1,2}):(\d{2}):(\d{2})(?:[.,:](\d{1,3}))?(?:[.,](\d{1,3}))?"
)
_LABELLED = {
    "barometer": re.compile(rf"\bBAROMETER\s*:\s*{_NUM}"),
    "h": re.compile(rf"(?:^|,)\s*H\s+{_NUM}\s*m\b"),
    "d": re.compile(rf"(?:^|,)\s*D\s+{_NUM}\s*m\b"),
    "hs": re.compile(rf"(?:^|,)\s*HS\s+{_NUM}\s*m/s"),
    "vs": re.compile(rf"(?:^|,)\s*VS\s+{_NUM}\s*m/s"),
    "dzoom": re.compile(rf"\bDZOOM\s+{_NUM}"),
}
_KEY_ALIASES = {"longtitude": "longitude", "lat": "latitude", "lon": "longitude", "altitude": "abs_alt"}


@dataclass(slots=True)
class SrtRecord:
    """What one cue says; None where the cue does not say it. Angles in degrees, lengths in metres."""

    line: int
    index: int | None = None
    start_s: float | None = None
    end_s: float | None = None
    clock: datetime | None = None
    """The drone's clock time as written (no time zone)."""
    lat: float | None = None
    lon: float | None = None
    rel_alt_m: float | None = None
    """Above the take-off point: ``rel_alt``, ``H`` or ``BAROMETER``."""
    abs_alt_m: float | None = None
    """``abs_alt`` or ``altitude``: DJI's "absolute" altitude (sea level on most models)."""
    gps_alt_m: float | None = None
    """Third value of ``GPS(...)``; its meaning varies by firmware."""
    home_lat: float | None = None
    home_lon: float | None = None
    gimbal_ypr: tuple[float, float, float] | None = None
    drone_ypr: tuple[float, float, float] | None = None
    zoom: float | None = None
    values: dict[str, str] = field(default_factory=dict)
    """Every ``key: value`` pair read from brackets, raw (camera settings and the rest)."""


def _seconds(h: str, m: str, s: str, frac: str) -> float | None:
    if int(m) >= 60 or int(s) >= 60:
        return None
    return int(h) * 3600 + int(m) * 60 + int(s) + int(frac) / 10 ** len(frac)


def _decode(data: bytes, problems: list[Problem]) -> str:
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        return data.decode("utf-16", errors="replace")
    text = data.decode("utf-8-sig", errors="replace")
    if "\ufffd" in text:
        line = text[: text.index("\ufffd")].count("\n") + 1
        problems.append(Problem("bytes that are not UTF-8 (replaced)", line=line, fmt="srt"))
    return text


def parse_srt(data: bytes | str) -> tuple[list[SrtRecord], list[Problem]]:
    """Every cue of a DJI SRT file as a record, and the problems met (with line numbers)."""
    problems: list[Problem] = []
    text = data if isinstance(data, str) else _decode(data, problems)
    lines = text.splitlines()
    if lines and not text.endswith(("\n", "\r")) and lines[-1].strip():
        problems.append(Problem("file ends in the middle of a line; that line is ignored", line=len(lines), fmt="srt"))
        lines = lines[:-1]
    cues: list[tuple[SrtRecord, list[str]]] = []
    pending_index: tuple[int, int] | None = None
    for number, raw in enumerate(lines, 1):
        line = raw.strip()
        if "-->" in line:
            cues.append((_start_cue(line, number, pending_index, problems), []))
            pending_index = None
            continue
        if pending_index is not None:
            _text_line(cues, str(pending_index[0]), pending_index[1], problems)
            pending_index = None
        if _INDEX.match(line):
            pending_index = (int(line), number)
        elif line:
            _text_line(cues, line, number, problems)
    if pending_index is not None:
        problems.append(Problem("cue number without a timing line (cut short?)", line=pending_index[1], fmt="srt"))
    records = []
    for record, text_lines in cues:
        if not text_lines:
            problems.append(Problem("cue without telemetry text (cut short?)", line=record.line, fmt="srt"))
            continue
        _fill(record, " ".join(text_lines), problems)
        records.append(record)
    return records, problems


def _start_cue(line: str, number: int, pending: tuple[int, int] | None, problems: list[Problem]) -> SrtRecord:
    record = SrtRecord(line=pending[1] if pending else number, index=pending[0] if pending else None)
    match = _TIMING.match(line)
    if match is None:
        problems.append(Problem(f"bad cue timing {line!r}", line=number, fmt="srt"))
        return record
    g = match.groups()
    record.start_s, record.end_s = _seconds(*g[:4]), _seconds(*g[4:])
    if record.start_s is None or record.end_s is None or record.end_s < record.start_s:
        problems.append(Problem(f"bad cue timing {line!r}", line=number, fmt="srt"))
        record.start_s = record.end_s = None
    return record


def _text_line(cues: list[tuple[SrtRecord, list[str]]], line: str, number: int, problems: list[Problem]) -> None:
    if cues:
        cues[-1][1].append(line)
    else:
        problems.append(Problem("text before the first cue; ignored", line=number, fmt="srt"))


def _number(record: SrtRecord, key: str, value: str, problems: list[Problem]) -> float | None:
    try:
        return float(value)
    except ValueError:
        problems.append(Problem(f"{key} is not a number: {value!r}", line=record.line, fmt="srt"))
        return None


def _fill(record: SrtRecord, text: str, problems: list[Problem]) -> None:
    text = _TAG.sub(" ", text)
    pairs: dict[str, str] = {}
    for group in _BRACKET.findall(text):
        for key, value in _PAIR.findall(group):
            pairs[_KEY_ALIASES.get(key.lower(), key.lower())] = value
    record.values = pairs
    outside = _BRACKET.sub(" ", text)

    def num(key: str) -> float | None:
        return _number(record, key, pairs[key], problems) if key in pairs else None

    record.lat, record.lon = num("latitude"), num("longitude")
    record.rel_alt_m, record.abs_alt_m = num("rel_alt"), num("abs_alt")
    gps = _GPS.search(outside)
    if gps is not None:
        if record.lat is None and record.lon is None:
            record.lon, record.lat = float(gps.group(1)), float(gps.group(2))
        record.gps_alt_m = float(gps.group(3)) if gps.group(3) else None
    home = _HOME.search(outside)
    if home is not None:
        record.home_lon, record.home_lat = float(home.group(1)), float(home.group(2))
    labelled = {key: float(m.group(1)) for key, rx in _LABELLED.items() if (m := rx.search(outside))}
    if record.rel_alt_m is None:
        record.rel_alt_m = labelled.get("h", labelled.get("barometer"))
    record.gimbal_ypr = _triple(num("gb_yaw"), num("gb_pitch"), num("gb_roll"))
    record.drone_ypr = _triple(num("drone_yaw"), num("drone_pitch"), num("drone_roll"))
    record.zoom = _zoom(num("dzoom_ratio"), num("dzoom"), labelled.get("dzoom"))
    record.clock = _clock(text, record, problems)


def _triple(a: float | None, b: float | None, c: float | None) -> tuple[float, float, float] | None:
    return None if a is None or b is None or c is None else (a, b, c)


def _zoom(ratio: float | None, dzoom: float | None, dzoom_label: float | None) -> float | None:
    if ratio is not None:
        return ratio / 10_000.0
    return dzoom if dzoom is not None else dzoom_label


def _clock(text: str, record: SrtRecord, problems: list[Problem]) -> datetime | None:
    match = _CLOCK.search(text)
    if match is None:
        return None
    year, month, day, hour, minute, second, ms, us = match.groups()
    micro = (int(ms.ljust(3, "0")) * 1000 if ms else 0) + (int(us.ljust(3, "0")) if us else 0)
    try:
        return datetime(int(year), int(month), int(day), int(hour), int(minute), int(second), micro)
    except ValueError:
        problems.append(Problem(f"bad clock time {match.group(0)!r}", line=record.line, fmt="srt"))
        return None
