"""Small builders shared by the protocol tests: samples and the byte streams made from them."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

from shared.contracts.common import (
    AltitudeReference,
    AngleFrame,
    Attitude,
    CameraState,
    GeoPosition,
    GimbalAttitude,
)
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.protocols.klv_telemetry import telemetry_to_local_set
from shared.protocols.mavlink_encode import MavlinkEncoder
from shared.protocols.mavlink_framing import tlog_record
from shared.protocols.st0601 import encode_local_set

T0 = datetime(2024, 5, 17, 9, 30, 0, tzinfo=UTC)
T0_US = int(T0.timestamp()) * 1_000_000


def sample(
    i: int = 0,
    *,
    gimbal: GimbalAttitude | None = None,
    camera: CameraState | None = None,
    alt_ref: AltitudeReference = AltitudeReference.MSL,
) -> Telemetry:
    """A plausible UAV sample, ``i`` tenths of a second after T0, moving north-east."""
    return Telemetry(
        asset="uav1",
        sample_time=T0 + timedelta(milliseconds=100 * i),
        source=TelemetrySource.SIM,
        position=GeoPosition(lat=45.07 + i * 1e-5, lon=7.68 + i * 1e-5, alt_m=320.0 + i * 0.5, alt_ref=alt_ref),
        platform=Attitude(yaw_deg=(30.0 + i) % 360.0, pitch_deg=2.5, roll_deg=-4.0),
        gimbal=gimbal
        if gimbal is not None
        else GimbalAttitude(yaw_deg=15.0, pitch_deg=-40.0, roll_deg=0.0, frame=AngleFrame.PLATFORM),
        camera=camera if camera is not None else CameraState(hfov_deg=62.0, vfov_deg=37.0),
    )


def klv_stream(count: int) -> bytes:
    """Concatenated ST 0601 packets of ``count`` samples."""
    return b"".join(encode_local_set(telemetry_to_local_set(sample(i))) for i in range(count))


def tlog_stream(count: int, *, latency_us: int = 4_000) -> bytes:
    """A .tlog of ``count`` samples (boot time 0 at T0), each message arriving ``latency_us`` late."""
    encoder = MavlinkEncoder()
    out = bytearray()
    for i in range(count):
        boot_ms = 100 * i
        for j, frame in enumerate(encoder.telemetry_frames(sample(i), boot_ms)):
            out += tlog_record(frame, T0_US + boot_ms * 1000 + latency_us + 200 * j)
    return bytes(out)
