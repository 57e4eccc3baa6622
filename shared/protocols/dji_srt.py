"""DJI .SRT subtitle telemetry: cues to records, across the formats of DJI models and firmware.

Handled layouts (field names as DJI writes them, typos included); the axis order of ``GPS(...)`` is a
property of the layout, read from the cue's own text, never guessed from the values:

- ``legacy`` (Phantom 3/4, Mavic Pro): ``HOME(lon,lat) 2017.08.05 14:11:51`` / ``GPS(lon,lat,n) BAROMETER:h``;
- ``matrice`` (Matrice 200/300 series): a clock line, then ``GPS(lat,lon,altM) BAROMETER:hM``: the metre
  unit written after the third value (and the barometer) marks this layout, whose order is latitude first;
- ``bracket`` (Mavic 2, Mini 2, Air 2S, Mavic 3, enterprise): ``[latitude: x] [longitude: y]`` (or
  ``[longtitude : y]``), ``[rel_alt: a abs_alt: b]`` or ``[altitude: b]``, optionally
  ``[gb_yaw: y gb_pitch: p gb_roll: r]`` and ``[dzoom_ratio: n]``, after a ``FrameCnt`` line and a clock line;
  some Mavic 2 firmware writes no ``-->`` timing line at all (a cue number, a clock line, the brackets);
- ``comma`` (Mavic Mini, Phantom 4 Pro / RTK): ``F/5.6, SS 400, ISO 100, EV 0, GPS (lon, lat, n),
  HOME (lon, lat, alt), D 698.70m, H 85.80m, H.S 2.88m/s, V.S 0.00m/s, F.PRY (p°, r°, y°), G.PRY (p°, r°, y°)``:
  aircraft (``F.PRY``) and gimbal (``G.PRY``) attitude written pitch, roll, yaw.

Parsing never raises: unreadable parts become problems with line numbers.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass, field
from datetime import datetime
from enum import StrEnum

from shared.protocols.errors import Problem

logger = logging.getLogger(__name__)

_TIMING = re.compile(r"^(\d+):(\d+):(\d+)[,.](\d+)\s*-->\s*(\d+):(\d+):(\d+)[,.](\d+)\s*$")
_INDEX = re.compile(r"^\d+$")
_TAG = re.compile(r"<[^>]*>")
_BRACKET = re.compile(r"\[([^\[\]]*)\]")
"""A bracket and its content (no brackets inside): splitting on it alternates outside text and contents."""
_PAIR = re.compile(r"([A-Za-z_]+)\s*:\s*([^\s,\]]+)")
_NUM = r"([-+]?\d+(?:\.\d+)?)"
_DEG = r"\s*°?\s*"
_GPS = re.compile(rf"\bGPS\s*\(\s*{_NUM}\s*,\s*{_NUM}\s*(?:,\s*{_NUM}\s*([mM])?\s*)?\)")
_HOME = re.compile(rf"\bHOME\s*\(\s*{_NUM}\s*,\s*{_NUM}\s*(?:,\s*{_NUM}\s*[mM]?\s*)?\)")
_PRY = re.compile(rf"\b([FG])\.PRY\s*\(\s*{_NUM}{_DEG},\s*{_NUM}{_DEG},\s*{_NUM}{_DEG}\)")
_CLOCK = re.compile(
    r"\b(\d{4})[-./](\d{1,2})[-./](\d{1,2})[ T]+(\d{1,2}):(\d{2}):(\d{2})(?:[.,:](\d{1,3}))?(?:[.,](\d{1,3}))?"
)
_LABELLED = {  # key: (a substring the label cannot be without, checked first because it is cheap; the label)
    "barometer": ("BAROMETER", re.compile(rf"\bBAROMETER\s*:\s*{_NUM}")),
    "h": ("H ", re.compile(rf"(?:^|,)\s*H\s+{_NUM}\s*m\b")),
    "d": ("D ", re.compile(rf"(?:^|,)\s*D\s+{_NUM}\s*m\b")),
    "hs": ("S ", re.compile(rf"(?:^|,)\s*H\.?S\s+{_NUM}\s*m/s")),
    "vs": ("S ", re.compile(rf"(?:^|,)\s*V\.?S\s+{_NUM}\s*m/s")),
    "dzoom": ("DZOOM", re.compile(rf"\bDZOOM\s+{_NUM}")),
}
_KEY_ALIASES = {"longtitude": "longitude", "lat": "latitude", "lon": "longitude", "altitude": "abs_alt"}
MAX_CACHED_KEYS = 512
_KEYS: dict[str, str] = {}
"""Bracket keys as written -> the normalized name (lower case, aliases), filled as keys are met."""
MAX_CUE_SECOND = 60
"""DJI writes ``00:00:59,000 --> 00:00:60,000``: a seconds field of 60 is carried into the minute."""


class SrtLayout(StrEnum):
    """The cue layouts DJI writes; each fixes the axis order of its positions."""

    LEGACY = "legacy"
    MATRICE = "matrice"
    BRACKET = "bracket"
    COMMA = "comma"


LAT_FIRST = frozenset({SrtLayout.MATRICE})
"""Layouts whose ``GPS(...)`` is (latitude, longitude, ...); the others write longitude first."""


@dataclass(slots=True)
class SrtRecord:
    """What one cue says; None where the cue does not say it. Angles in degrees, lengths in metres."""

    line: int
    index: int | None = None
    start_s: float | None = None
    end_s: float | None = None
    clock: datetime | None = None
    """The drone's clock time as written (no time zone)."""
    layout: SrtLayout | None = None
    lat: float | None = None
    lon: float | None = None
    rel_alt_m: float | None = None
    """Above the take-off point: ``rel_alt``, ``H`` or ``BAROMETER``."""
    abs_alt_m: float | None = None
    """``abs_alt`` or ``altitude``: DJI's "absolute" altitude (sea level on most models)."""
    gps_alt_m: float | None = None
    """Third value of ``GPS(...)``; its meaning varies by firmware (altitude, or satellites on comma lists)."""
    home_lat: float | None = None
    home_lon: float | None = None
    home_alt_m: float | None = None
    """Third value of ``HOME(...)`` where written; its reference is not documented."""
    distance_m: float | None = None
    """``D``: horizontal distance from the take-off point."""
    h_speed_m_s: float | None = None
    """``H.S`` / ``HS``: horizontal speed over ground."""
    v_speed_m_s: float | None = None
    """``V.S`` / ``VS``: vertical speed, positive climbing (as the pilot's app shows it)."""
    gimbal_ypr: tuple[float, float, float] | None = None
    """Gimbal yaw (from north), pitch (from the horizon), roll: ``gb_*`` or ``G.PRY``."""
    drone_ypr: tuple[float, float, float] | None = None
    """Aircraft yaw (from north), pitch, roll: ``drone_*`` or ``F.PRY``."""
    zoom: float | None = None
    values: dict[str, str] = field(default_factory=dict)
    """Every ``key: value`` pair read from brackets, raw (camera settings and the rest)."""


def _seconds(h: str, m: str, s: str, frac: str) -> float | None:
    if int(m) >= 60 or int(s) > MAX_CUE_SECOND:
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


class _Cues:
    """Cue boundaries as the lines go by: a timing line, or a cue number at a block start without one."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = problems
        self.cues: list[tuple[SrtRecord, list[str]]] = []
        self.pending: tuple[int, int, bool] | None = None
        """(cue number, its line, whether it opened a block) of a number line not yet placed."""

    def timing(self, line: str, number: int) -> None:
        pending = self.pending
        record = SrtRecord(line=pending[1] if pending else number, index=pending[0] if pending else None)
        self.pending = None
        self.cues.append((record, []))
        match = _TIMING.match(line)
        if match is None:
            self.problems.append(Problem(f"bad cue timing {line!r}", line=number, fmt="srt"))
            return
        g = match.groups()
        record.start_s, record.end_s = _seconds(*g[:4]), _seconds(*g[4:])
        if record.start_s is None or record.end_s is None or record.end_s < record.start_s:
            self.problems.append(Problem(f"bad cue timing {line!r}", line=number, fmt="srt"))
            record.start_s = record.end_s = None

    def text(self, line: str, number: int) -> None:
        pending = self.pending
        if pending is not None:
            self.pending = None
            if pending[2]:  # a number opening a block, then text: a cue without a timing line
                self.cues.append((SrtRecord(line=pending[1], index=pending[0]), []))
            else:
                self._add(str(pending[0]), pending[1])
        self._add(line, number)

    def number(self, value: int, number: int, block_start: bool) -> None:
        if self.pending is not None:
            self.text(str(value), number)
            return
        self.pending = (value, number, block_start)

    def finish(self) -> None:
        if self.pending is not None:
            self.problems.append(
                Problem("cue number without a timing line (cut short?)", line=self.pending[1], fmt="srt")
            )

    def _add(self, line: str, number: int) -> None:
        if self.cues:
            self.cues[-1][1].append(line)
        else:
            self.problems.append(Problem("text before the first cue; ignored", line=number, fmt="srt"))


def parse_srt(data: bytes | str) -> tuple[list[SrtRecord], list[Problem]]:
    """Every cue of a DJI SRT file as a record, and the problems met (with line numbers)."""
    problems: list[Problem] = []
    text = data if isinstance(data, str) else _decode(data, problems)
    lines = text.splitlines()
    if lines and not text.endswith(("\n", "\r")) and lines[-1].strip():
        problems.append(Problem("file ends in the middle of a line; that line is ignored", line=len(lines), fmt="srt"))
        lines = lines[:-1]
    cues = _Cues(problems)
    block_start = True
    for number, raw in enumerate(lines, 1):
        line = raw.strip()
        if not line:
            block_start = True
            continue
        if "-->" in line:
            cues.timing(line, number)
        elif line.isdigit() and _INDEX.match(line):
            cues.number(int(line), number, block_start)
        else:
            cues.text(line, number)
        block_start = False
    cues.finish()
    records = []
    for record, text_lines in cues.cues:
        if not text_lines:
            problems.append(Problem("cue without telemetry text (cut short?)", line=record.line, fmt="srt"))
            continue
        _fill(record, " ".join(text_lines), problems)
        records.append(record)
    return records, problems


def _number(record: SrtRecord, key: str, value: str, problems: list[Problem]) -> float | None:
    try:
        return float(value)
    except ValueError:
        problems.append(Problem(f"{key} is not a number: {value!r}", line=record.line, fmt="srt"))
        return None


def _key_name(key: str) -> str:
    """The normalized name of a bracket key (lower case, aliases), remembered for the next cues."""
    name = _KEY_ALIASES.get(key.lower(), key.lower())
    if len(_KEYS) < MAX_CACHED_KEYS:
        _KEYS[key] = name
    return name


def _layout(outside: str, has_brackets: bool, gps: re.Match[str] | None) -> SrtLayout | None:
    if has_brackets:
        return SrtLayout.BRACKET
    if gps is None:
        return None
    if outside[: gps.start()].rstrip().endswith(","):  # GPS is one item of a comma-separated list
        return SrtLayout.COMMA
    if gps.group(4) is not None:  # the metre unit after the third value
        return SrtLayout.MATRICE
    return SrtLayout.LEGACY


def _fill(record: SrtRecord, text: str, problems: list[Problem]) -> None:
    if "<" in text:
        text = _TAG.sub(" ", text)
    pairs: dict[str, str] = {}
    if "[" in text:
        parts = _BRACKET.split(text)
        outside = " ".join(parts[0::2])
        pairs = {_KEYS.get(key) or _key_name(key): value for key, value in _PAIR.findall(" ".join(parts[1::2]))}
    else:
        outside = text
    record.values = pairs

    def num(key: str) -> float | None:
        return _number(record, key, pairs[key], problems) if key in pairs else None

    record.lat, record.lon = num("latitude"), num("longitude")
    record.rel_alt_m, record.abs_alt_m = num("rel_alt"), num("abs_alt")
    gps = _GPS.search(outside) if "GPS" in outside else None
    record.layout = _layout(outside, "latitude" in pairs or "longitude" in pairs, gps)
    if gps is not None:
        if record.lat is None and record.lon is None:
            first, second = float(gps.group(1)), float(gps.group(2))
            record.lat, record.lon = (first, second) if record.layout in LAT_FIRST else (second, first)
        record.gps_alt_m = float(gps.group(3)) if gps.group(3) else None
    home = _HOME.search(outside) if "HOME" in outside else None
    if home is not None:
        record.home_lon, record.home_lat = float(home.group(1)), float(home.group(2))
        record.home_alt_m = float(home.group(3)) if home.group(3) else None
    labelled = {
        key: float(m.group(1))
        for key, (trigger, rx) in _LABELLED.items()
        if trigger in outside and (m := rx.search(outside))
    }
    if record.rel_alt_m is None:
        record.rel_alt_m = labelled.get("h", labelled.get("barometer"))
    record.distance_m = labelled.get("d")
    record.h_speed_m_s, record.v_speed_m_s = labelled.get("hs"), labelled.get("vs")
    record.gimbal_ypr = _triple(num("gb_yaw"), num("gb_pitch"), num("gb_roll"))
    record.drone_ypr = _triple(num("drone_yaw"), num("drone_pitch"), num("drone_roll"))
    if "PRY" in outside:
        for which, pitch, roll, yaw in _PRY.findall(outside):
            ypr = (float(yaw), float(pitch), float(roll))
            if which == "F":
                record.drone_ypr = ypr
            else:
                record.gimbal_ypr = ypr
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
