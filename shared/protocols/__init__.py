"""Byte-level telemetry protocols (MAVLink, MISB ST 0601 KLV, MPEG-TS, DJI SRT, JSON lines) to one contract."""

from shared.protocols.detect import TelemetryFormat, detect_format
from shared.protocols.errors import Problem, ProtocolError
from shared.protocols.reader import read_telemetry_bytes, read_telemetry_file

__all__ = [
    "Problem",
    "ProtocolError",
    "TelemetryFormat",
    "detect_format",
    "read_telemetry_bytes",
    "read_telemetry_file",
]
