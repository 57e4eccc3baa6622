"""A strict reader of CoT 2.0 events, as a TAK client would need them (shared by the unit and integration tests)."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from datetime import datetime

TYPE = re.compile(r"^a-[pufnasjhko](-[A-Z]+)+$")
HOW = re.compile(r"^[hm]-[a-z](-[a-z])*$")
TIME = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z$")
REQUIRED = ("version", "uid", "type", "how", "time", "start", "stale")


class InvalidCot(ValueError):
    """A message a TAK client would refuse or misread."""


@dataclass(frozen=True)
class Parsed:
    """The parts of a CoT event the tests compare."""

    root: ET.Element
    uid: str
    type: str
    time: datetime
    start: datetime
    stale: datetime
    lat: float
    lon: float
    hae: float
    ce: float
    le: float
    callsign: str
    course: float | None
    speed: float | None
    video_url: str | None

    def detail(self, tag: str) -> ET.Element | None:
        """One child of ``detail``."""
        return self.root.find(f"detail/{tag}")


def _time(text: str | None, what: str) -> datetime:
    if text is None or not TIME.match(text):
        raise InvalidCot(f"{what} {text!r} is not a CoT time")
    return datetime.fromisoformat(text.replace("Z", "+00:00"))


def _float(element: ET.Element, name: str) -> float:
    try:
        return float(element.get(name, ""))
    except ValueError as exc:
        raise InvalidCot(f"{element.tag}@{name} is not a number") from exc


def parse_cot(data: bytes) -> Parsed:
    """Parse and validate one CoT event; raises :class:`InvalidCot` (or ``ET.ParseError``)."""
    root = ET.fromstring(data)
    if root.tag != "event" or root.get("version") != "2.0":
        raise InvalidCot(f"not a CoT 2.0 event: <{root.tag} version={root.get('version')}>")
    missing = [a for a in REQUIRED if not root.get(a)]
    if missing:
        raise InvalidCot(f"event lacks {missing}")
    if not TYPE.match(root.get("type", "")) or not HOW.match(root.get("how", "")):
        raise InvalidCot(f"bad type {root.get('type')!r} or how {root.get('how')!r}")
    time, start, stale = (_time(root.get(a), a) for a in ("time", "start", "stale"))
    if stale < start:
        raise InvalidCot("stale before start")
    point, detail = root.find("point"), root.find("detail")
    if point is None or detail is None:
        raise InvalidCot("event lacks point or detail")
    lat, lon = _float(point, "lat"), _float(point, "lon")
    hae, ce, le = _float(point, "hae"), _float(point, "ce"), _float(point, "le")
    if not (-90 <= lat <= 90 and -180 <= lon <= 180) or ce < 0 or le < 0:
        raise InvalidCot(f"point out of range: {lat}, {lon}, ce {ce}, le {le}")
    contact = detail.find("contact")
    if contact is None or not contact.get("callsign"):
        raise InvalidCot("detail lacks contact@callsign")
    track = detail.find("track")
    course = speed = None
    if track is not None:
        course, speed = _float(track, "course"), _float(track, "speed")
        if not (0 <= course < 360 and speed >= 0):
            raise InvalidCot(f"track out of range: course {course}, speed {speed}")
    video = detail.find("__video")
    video_url = None if video is None else video.get("url")
    if video is not None and not (video_url or "").startswith(("http://", "https://")):
        raise InvalidCot(f"__video without an http(s) url: {video_url!r}")
    return Parsed(
        root,
        root.get("uid", ""),
        root.get("type", ""),
        time,
        start,
        stale,
        lat,
        lon,
        hae,
        ce,
        le,
        contact.get("callsign", ""),
        course,
        speed,
        video_url,
    )
