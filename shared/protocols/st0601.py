"""MISB ST 0601 UAS Datalink Local Set: one packet to and from bytes, with the standard integer mappings."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace

from shared.protocols.errors import ProtocolError, Truncated
from shared.protocols.klv import (
    KEY_LEN,
    bcc16,
    ber_length,
    encode_item,
    iter_items,
    keys_match,
    read_ber_length,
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

    @property
    def error_value(self) -> int | None:
        """The raw integer that means "out of range / not available", if the tag has one."""
        return -(1 << (8 * self.size - 1)) if self.signed else None

    def _scale(self) -> float:
        if self.signed:
            return ((1 << (8 * self.size)) - 2) / (2 * self.hi)
        return ((1 << (8 * self.size)) - 1) / (self.hi - self.lo)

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
    23: Mapping("frame_center_lat_deg", 4, True, -90.0, 90.0),
    24: Mapping("frame_center_lon_deg", 4, True, -180.0, 180.0),
    25: Mapping("frame_center_elevation_m", 2, False, -900.0, 19_000.0),
    90: Mapping("platform_pitch_deg", 4, True, -90.0, 90.0),
    91: Mapping("platform_roll_deg", 4, True, -90.0, 90.0),
}
FULL_RANGE_TAGS = {6: 90, 7: 91}
"""Short-range tag -> full-range tag carrying the same value (ST 0601 tags 90, 91)."""


@dataclass(frozen=True, slots=True)
class UasLocalSet:
    """The decoded content of one UAS Datalink LS packet; None means absent or reported out of range.

    Angles in degrees (platform relative to true north and local level, sensor relative to the
    platform), altitudes in metres above mean sea level, time in microseconds since 1970 (UTC).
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
    ls_version: int | None = None
    present: frozenset[str] = field(default=frozenset())
    """Names of the fields this packet carried (an error value counts as carried, with value None)."""
    other_items: tuple[tuple[int, bytes], ...] = ()
    """Items of tags this module does not map, kept as raw bytes in packet order."""

    def merged_onto(self, previous: UasLocalSet) -> UasLocalSet:
        """``previous`` updated with what this packet carried (ST 0601 lets packets omit unchanged tags)."""
        updates = {name: getattr(self, name) for name in self.present}
        return replace(previous, **updates, present=previous.present | self.present)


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
    if not keys_match(bytes(data[pos : pos + KEY_LEN]), UAS_LS_KEY):
        raise ProtocolError("not a UAS Datalink Local Set key", offset=pos, fmt="klv")
    value_at, end = packet_span(data, pos)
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
    raw: dict[int, tuple[bytes, int]] = {}
    other: list[tuple[int, bytes]] = []
    for item in iter_items(data, value_at, end - 4):
        if item.tag == TAG_CHECKSUM:
            raise ProtocolError("checksum item before the end of the packet", offset=item.offset, fmt="klv")
        if item.tag in MAPPINGS or item.tag in (TAG_TIME, TAG_LS_VERSION):
            raw[item.tag] = (item.value, item.offset)
        else:
            other.append((item.tag, item.value))
    return _from_raw(raw, tuple(other)), end


def _from_raw(raw: dict[int, tuple[bytes, int]], other: tuple[tuple[int, bytes], ...]) -> UasLocalSet:
    values: dict[str, object] = {}
    for tag, (value, offset) in raw.items():
        if tag == TAG_TIME:
            _check_size(tag, value, 8, offset)
            values["precision_time_us"] = int.from_bytes(value, "big")
        elif tag == TAG_LS_VERSION:
            _check_size(tag, value, 1, offset)
            values["ls_version"] = value[0]
        elif FULL_RANGE_TAGS.get(tag) not in raw:
            mapping = MAPPINGS[tag]
            _check_size(tag, value, mapping.size, offset)
            values[mapping.field] = mapping.decode(value)
    return UasLocalSet(**values, present=frozenset(values), other_items=other)  # type: ignore[arg-type]


def _check_size(tag: int, value: bytes, size: int, offset: int) -> None:
    if len(value) != size:
        raise ProtocolError(f"tag {tag} has {len(value)} bytes, expected {size}", offset=offset, fmt="klv")
