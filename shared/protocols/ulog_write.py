"""Writing PX4 ULog (.ulg) files: header, flag bits, formats, subscriptions and data (for tests and the bench).

Layout: 16-byte header (``ULog`` magic, version 1, start time in us), then messages of ``uint16 size,
uint8 type, payload``: ``B`` flag bits first, ``F`` formats (``topic:type field;...``), ``I`` info, then
the data section, ``A`` subscriptions (multi id, message id, topic) and ``D`` data (message id, packed
fields, little-endian, no padding). The topic layouts below are PX4 1.14's, for the fields the reader uses.
"""

from __future__ import annotations

import logging
import struct
from typing import BinaryIO

logger = logging.getLogger(__name__)

MAGIC = b"ULog\x01\x12\x35"
VERSION = 1
_TYPES = {
    "int8_t": "b",
    "uint8_t": "B",
    "int16_t": "h",
    "uint16_t": "H",
    "int32_t": "i",
    "uint32_t": "I",
    "int64_t": "q",
    "uint64_t": "Q",
    "float": "f",
    "double": "d",
    "bool": "?",
    "char": "c",
}
PX4_TOPICS: dict[str, list[str]] = {
    "vehicle_global_position": [
        "uint64_t timestamp",
        "uint64_t timestamp_sample",
        "double lat",
        "double lon",
        "float alt",
        "float alt_ellipsoid",
        "float delta_alt",
        "float eph",
        "float epv",
        "float terrain_alt",
        "uint8_t lat_lon_reset_counter",
        "uint8_t alt_reset_counter",
        "bool terrain_alt_valid",
        "bool dead_reckoning",
    ],
    "vehicle_local_position": [
        "uint64_t timestamp",
        "float x",
        "float y",
        "float z",
        "float vx",
        "float vy",
        "float vz",
        "double ref_lat",
        "double ref_lon",
        "float ref_alt",
        "float heading",
    ],
    "vehicle_attitude": [
        "uint64_t timestamp",
        "uint64_t timestamp_sample",
        "float[4] q",
        "float[4] delta_q_reset",
        "uint8_t quat_reset_counter",
    ],
    "sensor_gps": [
        "uint64_t timestamp",
        "uint64_t time_utc_usec",
        "int32_t lat",
        "int32_t lon",
        "int32_t alt",
        "int32_t alt_ellipsoid",
        "float vel_m_s",
        "float vel_n_m_s",
        "float vel_e_m_s",
        "float vel_d_m_s",
        "uint8_t fix_type",
        "uint8_t satellites_used",
    ],
    "gimbal_device_attitude_status": [
        "uint64_t timestamp",
        "uint8_t target_system",
        "uint8_t target_component",
        "uint16_t device_flags",
        "float[4] q",
        "float angular_velocity_x",
        "float angular_velocity_y",
        "float angular_velocity_z",
        "uint32_t failure_flags",
        "float delta_yaw",
        "float delta_yaw_velocity",
        "uint8_t gimbal_device_id",
    ],
    "battery_status": ["uint64_t timestamp", "float voltage_v", "float current_a", "float remaining"],
}
"""Topic -> fields (``type name``, arrays as ``type[n] name``) written here."""


def _codes(fields: list[str]) -> str:
    out = "<"
    for spec in fields:
        kind = spec.split(" ")[0]
        base, _, count = kind.partition("[")
        out += (count.rstrip("]") if count else "") + _TYPES[base]
    return out


class UlogWriter:
    """Writes one ULog file; topics are declared on first use, then each ``write`` adds one data message."""

    def __init__(self, out: BinaryIO, start_us: int = 0, topics: dict[str, list[str]] | None = None) -> None:
        self._out = out
        self._topics = dict(PX4_TOPICS if topics is None else topics)
        self._ids: dict[tuple[str, int], tuple[int, struct.Struct]] = {}
        self._formats_written = False
        out.write(MAGIC + bytes([VERSION]) + struct.pack("<Q", start_us))
        self._message(b"B", bytes(16) + struct.pack("<3Q", 0, 0, 0))
        self.messages = 0

    def _message(self, kind: bytes, payload: bytes) -> None:
        self._out.write(struct.pack("<HB", len(payload), kind[0]) + payload)

    def info(self, key: str, value: str) -> None:
        """An information message (``char[n] key``: a string such as ``sys_name``); before any data."""
        encoded = value.encode()
        name = f"char[{len(encoded)}] {key}".encode()
        self._message(b"I", bytes([len(name)]) + name + encoded)

    def _formats(self) -> None:
        for topic, fields in self._topics.items():
            self._message(b"F", f"{topic}:{';'.join(fields)};".encode())
        self._formats_written = True

    def write(self, topic: str, values: list[float | int | bool], multi_id: int = 0) -> None:
        """One data message of ``topic`` (instance ``multi_id``), values in field order (arrays flattened)."""
        if not self._formats_written:
            self._formats()
        key = (topic, multi_id)
        found = self._ids.get(key)
        if found is None:
            msg_id = len(self._ids)
            found = (msg_id, struct.Struct(_codes(self._topics[topic])))
            self._ids[key] = found
            self._message(b"A", struct.pack("<BH", multi_id, msg_id) + topic.encode())
        msg_id, packer = found
        self._message(b"D", struct.pack("<H", msg_id) + packer.pack(*values))
        self.messages += 1
