"""A simulated camera's video as a real sensor sends it: H.264 in MPEG-TS over UDP with MISB ST 0601 KLV.

Every frame goes out with its KLV packet (STANAG 4609): the precision time stamp is the frame's capture
time, the sensor position (MSL), platform attitude, sensor angles relative to the platform and field of
view are the reported pose at that time, as an ingest receiving it would attach to the frame.
"""

from __future__ import annotations

import logging
from datetime import datetime

import numpy as np

from shared.contracts.common import AltitudeReference, GeoPosition, Pose
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.media.h264 import H264Settings
from shared.media.mpegts import TsWriter
from shared.media.udp import DatagramSink
from shared.protocols.klv_telemetry import telemetry_to_local_set
from shared.protocols.sample import sample_id
from shared.protocols.st0601 import encode_local_set

logger = logging.getLogger(__name__)

KEYFRAME_INTERVAL_S = 0.5
"""A viewer or receiver that joins waits at most this long for a picture."""
VBV_BUFFER_S = 0.25
"""Rate-control buffer: keeps a keyframe of the noisy simulated image to a quarter second of the bit rate."""


def frame_klv(asset: str, pose: Pose, capture_time: datetime, geoid_undulation_m: float) -> bytes:
    """The ST 0601 packet of one frame: its capture time and the pose reported for it (ellipsoidal heights in)."""
    pos = pose.position
    alt = pos.alt_m - geoid_undulation_m if pos.alt_ref is AltitudeReference.ELLIPSOID else pos.alt_m
    sample = Telemetry(
        id=sample_id(asset, TelemetrySource.SIM, capture_time),
        asset=asset,
        sample_time=capture_time,
        source=TelemetrySource.SIM,
        position=GeoPosition(lat=pos.lat, lon=pos.lon, alt_m=alt, alt_ref=AltitudeReference.MSL),
        platform=pose.platform,
        gimbal=pose.gimbal,
        camera=pose.camera,
        velocity=pose.velocity,
    )
    return encode_local_set(telemetry_to_local_set(sample))


class CameraStream:
    """One camera's transport stream to one UDP address."""

    def __init__(self, address: tuple[str, int], size: tuple[int, int], fps: float, bitrate_kbps: int) -> None:
        self.address = address
        self.sink = DatagramSink(address)
        settings = H264Settings(
            fps=fps, bitrate_kbps=bitrate_kbps, keyframe_interval_s=KEYFRAME_INTERVAL_S, vbv_buffer_s=VBV_BUFFER_S
        )
        self.writer = TsWriter(self.sink, size, settings)

    def write(self, image: np.ndarray, t_s: float, klv: bytes | None) -> int:
        """Encode and send the frame captured at world time ``t_s`` with its KLV; returns its PTS."""
        return self.writer.write(image, t_s, klv)

    def close(self) -> None:
        """End the stream and close the socket."""
        try:
            self.writer.close()
        finally:
            self.sink.close()
