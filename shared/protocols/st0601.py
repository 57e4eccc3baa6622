"""MISB ST 0601 UAS Datalink Local Set: one packet to and from bytes, with the standard integer mappings."""

from __future__ import annotations

import collections.abc
import logging
import math
import operator
import struct
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from dataclasses import field as dataclass_field
from typing import Any

from shared.protocols.errors import ProtocolError, Truncated
from shared.protocols.klv import (
    KEY_LEN,
    bcc16,
    ber_length,
    encode_item,
    keys_match,
    read_ber_length,
    read_ber_oid,
)

logger = logging.getLogger(__name__)

UAS_LS_KEY = bytes.fromhex("060E2B34020B01010E01030101000000")
TAG_CHECKSUM = 1
TAG_TIME = 2
TAG_LS_VERSION = 65
LS_VERSION = 17
MAX_PACKET_BYTES = 65_536
"""Larger declared lengths are taken as corruption rather than waited for."""


@dataclass(frozen=True, slots=True)
class Mapping:
    """How one tag's float value maps to a big-endian integer of ``size`` bytes (ST 0601 fixed mappings).

    Unsigned: ``lo..hi`` over ``0..2^n-1``. Signed: ``-hi..hi`` over ``±(2^(n-1)-1)``, the most negative
    integer being the "reserved / out of range" value, decoded as None.
    """

    field: str
    size: int
    signed: bool
    lo: float
    hi: float
    wraps: bool = False
    scale: float = dataclass_field(init=False)
    """Integer steps per unit of the value."""

    def __post_init__(self) -> None:
        if self.signed:
            scale = ((1 << (8 * self.size)) - 2) / (2 * self.hi)
        else:
            scale = ((1 << (8 * self.size)) - 1) / (self.hi - self.lo)
        object.__setattr__(self, "scale", scale)

    @property
    def error_value(self) -> int | None:
        """The raw integer that means "out of range / not available", if the tag has one."""
        return -(1 << (8 * self.size - 1)) if self.signed else None

    def _scale(self) -> float:
        return self.scale

    def encode(self, value: float) -> bytes:
        """Integer bytes of ``value``; signed tags out of range get the error value, others raise."""
        if not math.isfinite(value):
            raise ValueError(f"{self.field}: not a finite number: {value}")
        if self.wraps:
            value = math.fmod(value, 360.0) % 360.0
        if self.signed:
            raw = self.error_value if abs(value) > self.hi else round(value * self._scale())
        else:
            if not self.lo <= value <= self.hi:
                raise ValueError(f"{self.field}: {value} outside {self.lo}..{self.hi}")
            raw = round((value - self.lo) * self._scale())
        assert raw is not None
        return raw.to_bytes(self.size, "big", signed=self.signed)

    def decode(self, raw_bytes: bytes) -> float | None:
        """The float value of integer bytes, or None for the error value."""
        raw = int.from_bytes(raw_bytes, "big", signed=self.signed)
        if raw == self.error_value:
            return None
        if self.signed:
            return raw / self._scale()
        return self.lo + raw / self._scale()

    @property
    def resolution(self) -> float:
        """One integer step, in the value's unit."""
        return 1.0 / self._scale()


MAPPINGS: dict[int, Mapping] = {
    5: Mapping("platform_heading_deg", 2, False, 0.0, 360.0, wraps=True),
    6: Mapping("platform_pitch_deg", 2, True, -20.0, 20.0),
    7: Mapping("platform_roll_deg", 2, True, -50.0, 50.0),
    13: Mapping("sensor_lat_deg", 4, True, -90.0, 90.0),
    14: Mapping("sensor_lon_deg", 4, True, -180.0, 180.0),
    15: Mapping("sensor_true_alt_m", 2, False, -900.0, 19_000.0),
    16: Mapping("sensor_hfov_deg", 2, False, 0.0, 180.0),
    17: Mapping("sensor_vfov_deg", 2, False, 0.0, 180.0),
    18: Mapping("sensor_rel_azimuth_deg", 4, False, 0.0, 360.0, wraps=True),
    19: Mapping("sensor_rel_elevation_deg", 4, True, -180.0, 180.0),
    20: Mapping("sensor_rel_roll_deg", 4, False, 0.0, 360.0, wraps=True),
    21: Mapping("slant_range_m", 4, False, 0.0, 5_000_000.0),
    22: Mapping("target_width_m", 2, False, 0.0, 10_000.0),
    23: Mapping("frame_center_lat_deg", 4, True, -90.0, 90.0),
    24: Mapping("frame_center_lon_deg", 4, True, -180.0, 180.0),
    25: Mapping("frame_center_elevation_m", 2, False, -900.0, 19_000.0),
    26: Mapping("offset_corner_lat1_deg", 2, True, -0.075, 0.075),
    27: Mapping("offset_corner_lon1_deg", 2, True, -0.075, 0.075),
    28: Mapping("offset_corner_lat2_deg", 2, True, -0.075, 0.075),
    29: Mapping("offset_corner_lon2_deg", 2, True, -0.075, 0.075),
    30: Mapping("offset_corner_lat3_deg", 2, True, -0.075, 0.075),
    31: Mapping("offset_corner_lon3_deg", 2, True, -0.075, 0.075),
    32: Mapping("offset_corner_lat4_deg", 2, True, -0.075, 0.075),
    33: Mapping("offset_corner_lon4_deg", 2, True, -0.075, 0.075),
    75: Mapping("sensor_ellipsoid_height_m", 2, False, -900.0, 19_000.0),
    78: Mapping("frame_center_hae_m", 2, False, -900.0, 19_000.0),
    82: Mapping("corner_lat1_deg", 4, True, -90.0, 90.0),
    83: Mapping("corner_lon1_deg", 4, True, -180.0, 180.0),
    84: Mapping("corner_lat2_deg", 4, True, -90.0, 90.0),
    85: Mapping("corner_lon2_deg", 4, True, -180.0, 180.0),
    86: Mapping("corner_lat3_deg", 4, True, -90.0, 90.0),
    87: Mapping("corner_lon3_deg", 4, True, -180.0, 180.0),
    88: Mapping("corner_lat4_deg", 4, True, -90.0, 90.0),
    89: Mapping("corner_lon4_deg", 4, True, -180.0, 180.0),
    90: Mapping("platform_pitch_deg", 4, True, -90.0, 90.0),
    91: Mapping("platform_roll_deg", 4, True, -90.0, 90.0),
}
FULL_RANGE_TAGS = {6: 90, 7: 91}
"""Short-range tag -> full-range tag carrying the same value (ST 0601 tags 90, 91)."""


@dataclass(frozen=True, slots=True)
class UasLocalSet:
    """The decoded content of one UAS Datalink LS packet; None means absent or reported out of range.

    Angles in degrees (platform relative to true north and local level, sensor relative to the
    platform), altitudes in metres above mean sea level (``*_ellipsoid_height_m``, ``*_hae_m``: above the
    WGS84 ellipsoid), time in microseconds since 1970 (UTC). Image corners are numbered as ST 0601 does:
    1 upper left, 2 upper right, 3 lower right, 4 lower left; ``offset_corner_*`` are offsets from the
    frame centre (tags 26-33), ``corner_*`` full positions (tags 82-89).
    """

    precision_time_us: int | None = None
    platform_heading_deg: float | None = None
    platform_pitch_deg: float | None = None
    platform_roll_deg: float | None = None
    sensor_lat_deg: float | None = None
    sensor_lon_deg: float | None = None
    sensor_true_alt_m: float | None = None
    sensor_hfov_deg: float | None = None
    sensor_vfov_deg: float | None = None
    sensor_rel_azimuth_deg: float | None = None
    sensor_rel_elevation_deg: float | None = None
    sensor_rel_roll_deg: float | None = None
    slant_range_m: float | None = None
    frame_center_lat_deg: float | None = None
    frame_center_lon_deg: float | None = None
    frame_center_elevation_m: float | None = None
    target_width_m: float | None = None
    offset_corner_lat1_deg: float | None = None
    offset_corner_lon1_deg: float | None = None
    offset_corner_lat2_deg: float | None = None
    offset_corner_lon2_deg: float | None = None
    offset_corner_lat3_deg: float | None = None
    offset_corner_lon3_deg: float | None = None
    offset_corner_lat4_deg: float | None = None
    offset_corner_lon4_deg: float | None = None
    sensor_ellipsoid_height_m: float | None = None
    frame_center_hae_m: float | None = None
    corner_lat1_deg: float | None = None
    corner_lon1_deg: float | None = None
    corner_lat2_deg: float | None = None
    corner_lon2_deg: float | None = None
    corner_lat3_deg: float | None = None
    corner_lon3_deg: float | None = None
    corner_lat4_deg: float | None = None
    corner_lon4_deg: float | None = None
    ls_version: int | None = None
    present: frozenset[str] = field(default=frozenset())
    """Names of the fields this packet carried (an error value counts as carried, with value None)."""
    other_items: tuple[tuple[int, bytes], ...] = ()
    """Items of tags this module does not map, kept as raw bytes in packet order."""

    def corners(self) -> list[tuple[float, float]] | None:
        """(lat, lon) of the four image corners (1..4): full positions, else centre plus offsets; None if not all."""
        return corners_of({name: getattr(self, name) for name in CORNER_FIELDS})

    def values(self) -> dict[str, Any]:
        """The fields this packet carried, by name (see ``present``)."""
        return {name: getattr(self, name) for name in self.present}

    def merged_onto(self, previous: UasLocalSet) -> UasLocalSet:
        """``previous`` updated with what this packet carried (ST 0601 lets packets omit unchanged tags)."""
        updates = {name: getattr(self, name) for name in self.present}
        return replace(previous, **updates, present=previous.present | self.present)


_FULL_CORNERS = [(f"corner_lat{i}_deg", f"corner_lon{i}_deg") for i in range(1, 5)]
_OFFSET_CORNERS = [(f"offset_corner_lat{i}_deg", f"offset_corner_lon{i}_deg") for i in range(1, 5)]
_FULL_CORNER_NAMES = [name for pair in _FULL_CORNERS for name in pair]
_OFFSET_CORNER_NAMES = [name for pair in _OFFSET_CORNERS for name in pair]
CORNER_FIELDS = [name for pair in _FULL_CORNERS + _OFFSET_CORNERS for name in pair] + [
    "frame_center_lat_deg",
    "frame_center_lon_deg",
]


def corners_of(values: collections.abc.Mapping[str, Any]) -> list[tuple[float, float]] | None:
    """:meth:`UasLocalSet.corners` of local-set values by field name."""
    get = values.get
    full: list[Any] = [get(name) for name in _FULL_CORNER_NAMES]
    if None not in full:
        return list(zip(full[0::2], full[1::2], strict=True))
    lat0, lon0 = get("frame_center_lat_deg"), get("frame_center_lon_deg")
    offsets: list[Any] = [get(name) for name in _OFFSET_CORNER_NAMES]
    if lat0 is None or lon0 is None or None in offsets:
        return None
    return [(lat0 + dlat, lon0 + dlon) for dlat, dlon in zip(offsets[0::2], offsets[1::2], strict=True)]


def build_packet(items: list[tuple[int, bytes]]) -> bytes:
    """A complete LS packet (key, BER length, the items, a correct checksum item) from raw items."""
    body = b"".join(encode_item(tag, value) for tag, value in items)
    value_len = len(body) + 4
    head = UAS_LS_KEY + ber_length(value_len) + body + bytes([TAG_CHECKSUM, 2])
    return head + bcc16(head).to_bytes(2, "big")


def encode_local_set(ls: UasLocalSet) -> bytes:
    """Bytes of one LS packet: tag 2 first, the mapped tags in order, tag 65, raw extras, checksum last."""
    items: list[tuple[int, bytes]] = []
    if ls.precision_time_us is not None:
        items.append((TAG_TIME, ls.precision_time_us.to_bytes(8, "big")))
    for tag, mapping in MAPPINGS.items():
        value = getattr(ls, mapping.field)
        if value is None or tag in FULL_RANGE_TAGS.values():
            continue
        items.append((tag, mapping.encode(value)))
        full_tag = FULL_RANGE_TAGS.get(tag)
        if full_tag is not None and abs(value) > mapping.hi:
            items.append((full_tag, MAPPINGS[full_tag].encode(value)))
    if ls.ls_version is not None:
        items.append((TAG_LS_VERSION, bytes([ls.ls_version])))
    items.extend(ls.other_items)
    return build_packet(items)


def packet_span(data: bytes, pos: int) -> tuple[int, int]:
    """(start of the value, end of the packet) of the KLV packet whose key starts at ``pos``."""
    if len(data) - pos < KEY_LEN:
        raise Truncated("truncated: key cut short", offset=pos, fmt="klv")
    length, value_at = read_ber_length(data, pos + KEY_LEN)
    if length > MAX_PACKET_BYTES:
        raise ProtocolError(f"implausible packet length {length}", offset=pos + KEY_LEN, fmt="klv")
    end = value_at + length
    if end > len(data):
        raise Truncated(f"truncated: packet needs {end - pos} bytes, {len(data) - pos} present", offset=pos, fmt="klv")
    return value_at, end


def decode_local_set(data: bytes, pos: int = 0) -> tuple[UasLocalSet, int]:
    """Decode the LS packet starting at ``pos``; returns it and where it ends.

    Raises ProtocolError (with the byte offset) for a wrong key, a truncated packet, a missing or
    wrong checksum, or a malformed item.
    """
    (values, other), end = decode_values(data, pos)
    return UasLocalSet(**values, present=frozenset(values), other_items=other), end  # type: ignore[arg-type]


def decode_values(data: bytes, pos: int = 0) -> tuple[Values, int]:
    """:func:`decode_local_set` as the values carried (by field name) and the other items, without the
    dataclass, whose 45 frozen fields cost as much to set as the packet costs to read."""
    if not keys_match(bytes(data[pos : pos + KEY_LEN]), UAS_LS_KEY):
        raise ProtocolError("not a UAS Datalink Local Set key", offset=pos, fmt="klv")
    return decode_span(data, pos, *packet_span(data, pos))


def decode_span(data: bytes, pos: int, value_at: int, end: int) -> tuple[Values, int]:
    """:func:`decode_values` of a UAS LS packet at ``pos`` whose key was checked and whose span is known."""
    if end - value_at < 4 or data[end - 4] != TAG_CHECKSUM or data[end - 3] != 2:
        raise ProtocolError("checksum item (tag 1, 2 bytes) is not the last item", offset=end - 4, fmt="klv")
    stated = int.from_bytes(data[end - 2 : end], "big")
    computed = bcc16(bytes(data[pos : end - 2]))
    if stated != computed:
        raise ProtocolError(
            f"checksum mismatch: packet says 0x{stated:04x}, bytes sum to 0x{computed:04x}",
            offset=end - 2,
            fmt="klv",
        )
    return _items(data, value_at, end - 4), end


_SHORT_OF_FULL = {full: short for short, full in FULL_RANGE_TAGS.items()}
_DECODERS = {
    tag: (m.field, m.size, m.signed, m.lo, m.scale, m.error_value, _SHORT_OF_FULL.get(tag, 0), tag in FULL_RANGE_TAGS)
    for tag, m in MAPPINGS.items()
}


Item = tuple[int, int, int, int]
"""(tag, where the item starts, tag and length bytes, value bytes) within a local set's value."""
Values = tuple[dict[str, object], tuple[tuple[int, bytes], ...]]
_INT_CODES = {(1, False): "B", (1, True): "b", (2, False): "H", (2, True): "h", (4, False): "I", (4, True): "i"}
_INT_CODES |= {(8, False): "Q", (8, True): "q"}
MAX_LAYOUTS = 64
"""Packet layouts remembered (a stream uses one or a few; a hostile one cannot make the cache grow)."""


@dataclass(frozen=True, slots=True)
class _Layout:
    """The item layout of a packet seen before: which header bytes to compare, and one struct for every value."""

    header_at: Callable[[bytes], tuple[int, ...]]
    header: tuple[int, ...]
    unpack: Callable[[bytes], tuple[Any, ...]]
    signed_at: Callable[[tuple[Any, ...]], tuple[int, ...]]
    signed: tuple[tuple[str, float, int | None], ...]
    """Signed mapped values, picked from the unpacked tuple by ``signed_at``: (field name, scale, error value)."""
    unsigned_at: Callable[[tuple[Any, ...]], tuple[int, ...]]
    unsigned: tuple[tuple[str, float, float], ...]
    """Unsigned mapped values (no error value), picked by ``unsigned_at``: (field name, lo, scale)."""
    raw: tuple[tuple[int, str], ...]
    """Time stamp and version, taken as they are: (index, field name)."""
    other: tuple[tuple[int, int], ...]
    """Items of unmapped tags, kept as bytes: (index, tag)."""

    @classmethod
    def of(cls, section: bytes, items: list[Item], skipped: set[int]) -> _Layout:
        positions: list[int] = []
        codes = [">"]
        signed: list[tuple[int, str, float, int | None]] = []
        unsigned: list[tuple[int, str, float, float]] = []
        raw: list[tuple[int, str]] = []
        other: list[tuple[int, int]] = []
        for index, (tag, at, head, length) in enumerate(items):
            positions.extend(range(at, at + head))
            codes.append("x" * head)
            decoder = _DECODERS.get(tag)
            slot = len(signed) + len(unsigned) + len(raw) + len(other)
            if index in skipped:
                codes.append("x" * length)
            elif decoder is not None:
                name, size, is_signed, lo, scale, error, _, _ = decoder
                codes.append(_INT_CODES[size, is_signed])
                if is_signed:
                    signed.append((slot, name, scale, error))
                else:
                    unsigned.append((slot, name, lo, scale))
            elif tag == TAG_TIME:
                codes.append("Q")
                raw.append((slot, "precision_time_us"))
            elif tag == TAG_LS_VERSION:
                codes.append("B")
                raw.append((slot, "ls_version"))
            else:
                codes.append(f"{length}s")
                other.append((slot, tag))
        getter = operator.itemgetter(*positions) if len(positions) > 1 else _single(positions)
        unpack = struct.Struct("".join(codes)).unpack
        return cls(
            getter,
            tuple(getter(section)),
            unpack,
            _picker([i for i, *_ in signed]),
            tuple((name, scale, error) for _, name, scale, error in signed),
            _picker([i for i, *_ in unsigned]),
            tuple((name, lo, scale) for _, name, lo, scale in unsigned),
            tuple(raw),
            tuple(other),
        )

    def values(self, section: bytes) -> Values | None:
        """The section's values if it has this layout, else None (as :func:`_read_items` reads them)."""
        if self.header_at(section) != self.header:
            return None
        got = self.unpack(section)
        values: dict[str, object] = {
            name: lo + raw / scale for (name, lo, scale), raw in zip(self.unsigned, self.unsigned_at(got), strict=True)
        }
        values.update(
            {
                name: None if raw == error else raw / scale
                for (name, scale, error), raw in zip(self.signed, self.signed_at(got), strict=True)
            }
        )
        values.update({name: got[i] for i, name in self.raw})
        return values, tuple((tag, got[i]) for i, tag in self.other)


def _picker(indices: list[int]) -> Callable[[tuple[Any, ...]], tuple[Any, ...]]:
    """A function taking the items at ``indices`` of a tuple, always as a tuple."""
    if len(indices) > 1:
        return operator.itemgetter(*indices)
    return lambda values: tuple(values[i] for i in indices)


def _single(positions: list[int]) -> Callable[[bytes], tuple[int, ...]]:
    return lambda section: tuple(section[i] for i in positions)


_LAYOUTS: dict[int, list[_Layout]] = {}


def _items(data: bytes, start: int, stop: int) -> Values:
    """The mapped values (by field name) and the other items of a local set's value ``data[start:stop]``.

    A stream repeats one packet layout (the same tags, in the same order, with the same lengths): the values
    of a packet whose tag and length bytes are those of a layout seen before come out of one struct; any
    other packet is read item by item (:func:`_read_items`), and its layout remembered.
    """
    section = bytes(data[start:stop])
    known = _LAYOUTS.get(len(section), [])
    for layout in known:
        found = layout.values(section)
        if found is not None:
            return found
    values, other, items, skipped = _read_items(section)
    if len(_LAYOUTS) < MAX_LAYOUTS and len(known) < 4:
        _LAYOUTS.setdefault(len(section), []).append(_Layout.of(section, items, skipped))
    return values, other


def _read_items(data: bytes) -> tuple[dict[str, object], tuple[tuple[int, bytes], ...], list[Item], set[int]]:
    """Item by item: tags and lengths are BER (one-byte forms inline), values as :meth:`Mapping.decode`."""
    values: dict[str, object] = {}
    other: list[tuple[int, bytes]] = []
    items: list[Item] = []
    skipped: set[int] = set()
    full_seen: dict[int, int] = {}
    pos, stop = 0, len(data)
    while pos < stop:
        at = pos
        tag = data[pos]
        if tag & 0x80:
            tag, pos = read_ber_oid(data, pos, stop)
        else:
            pos += 1
        if pos >= stop:
            raise Truncated("truncated: length byte missing", offset=pos, fmt="klv")
        length = data[pos]
        if length & 0x80:
            length, pos = read_ber_length(data, pos, end=stop)
        else:
            pos += 1
        after = pos + length
        if after > stop:
            raise ProtocolError(f"item tag {tag} claims {length} bytes, only {stop - pos} left", offset=at, fmt="klv")
        items.append((tag, at, pos - at, length))
        decoder = _DECODERS.get(tag)
        if decoder is not None:
            name, size, signed, lo, scale, error, short_of, has_full = decoder
            if length != size:
                raise ProtocolError(f"tag {tag} has {length} bytes, expected {size}", offset=at, fmt="klv")
            if short_of:
                full_seen[short_of] = len(items) - 1
                for i, (earlier, *_) in enumerate(items[:-1]):  # a short-range tag before it is superseded
                    if earlier == short_of:
                        skipped.add(i)
            elif has_full and tag in full_seen:  # the full-range tag of this value came first: it wins
                skipped.add(len(items) - 1)
                pos = after
                continue
            raw = int.from_bytes(data[pos:after], "big", signed=signed)
            values[name] = None if raw == error else (raw / scale if signed else lo + raw / scale)
        elif tag == TAG_TIME:
            _check_size(tag, data[pos:after], 8, at)
            values["precision_time_us"] = int.from_bytes(data[pos:after], "big")
        elif tag == TAG_LS_VERSION:
            _check_size(tag, data[pos:after], 1, at)
            values["ls_version"] = data[pos]
        elif tag == TAG_CHECKSUM:
            raise ProtocolError("checksum item before the end of the packet", offset=at, fmt="klv")
        else:
            other.append((tag, bytes(data[pos:after])))
        pos = after
    return values, tuple(other), items, skipped


def _check_size(tag: int, value: bytes, size: int, offset: int) -> None:
    if len(value) != size:
        raise ProtocolError(f"tag {tag} has {len(value)} bytes, expected {size}", offset=offset, fmt="klv")
