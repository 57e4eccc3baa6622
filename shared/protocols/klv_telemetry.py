"""MISB ST 0601 packets to and from normalized telemetry (sensor position MSL, gimbal relative to platform)."""

from __future__ import annotations

import logging

from shared.contracts.common import (
    AltitudeReference,
    AngleFrame,
    Attitude,
    CameraState,
    GeoPosition,
    GimbalAttitude,
)
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.protocols.errors import Problem, ProtocolError
from shared.protocols.rotations import gimbal_in_platform, wrap_deg
from shared.protocols.sample import from_unix_us, sample_id, to_unix_us
from shared.protocols.st0601 import LS_VERSION, UasLocalSet

logger = logging.getLogger(__name__)


def _fov(value: float | None) -> float | None:
    return value if value is not None and 0.0 < value < 180.0 else None


def local_set_to_telemetry(ls: UasLocalSet, asset: str, *, offset: int | None = None) -> Telemetry:
    """One sample from a (merged) local set; raises ProtocolError when time, position or attitude lack."""
    if ls.precision_time_us is None:
        raise ProtocolError("packet has no precision time stamp (tag 2)", offset=offset, fmt="klv")
    position = (ls.sensor_lat_deg, ls.sensor_lon_deg, ls.sensor_true_alt_m)
    lat, lon, alt = position
    if lat is None or lon is None or alt is None:
        raise ProtocolError("no sensor position yet (tags 13, 14, 15)", offset=offset, fmt="klv")
    heading, pitch, roll = ls.platform_heading_deg, ls.platform_pitch_deg, ls.platform_roll_deg
    if heading is None or pitch is None or roll is None:
        raise ProtocolError("no platform attitude yet (tags 5, 6/90, 7/91)", offset=offset, fmt="klv")
    sample_time = from_unix_us(ls.precision_time_us, fmt="klv", offset=offset)
    gimbal = None
    if ls.sensor_rel_azimuth_deg is not None and ls.sensor_rel_elevation_deg is not None:
        gimbal = GimbalAttitude(
            yaw_deg=wrap_deg(ls.sensor_rel_azimuth_deg),
            pitch_deg=ls.sensor_rel_elevation_deg,
            roll_deg=wrap_deg(ls.sensor_rel_roll_deg or 0.0),
            frame=AngleFrame.PLATFORM,
        )
    hfov, vfov = _fov(ls.sensor_hfov_deg), _fov(ls.sensor_vfov_deg)
    camera = CameraState(hfov_deg=hfov, vfov_deg=vfov) if hfov is not None or vfov is not None else None
    return Telemetry(
        id=sample_id(asset, TelemetrySource.KLV, sample_time),
        asset=asset,
        sample_time=sample_time,
        source=TelemetrySource.KLV,
        position=GeoPosition(lat=lat, lon=lon, alt_m=alt, alt_ref=AltitudeReference.MSL),
        platform=Attitude(yaw_deg=heading % 360.0, pitch_deg=pitch, roll_deg=roll),
        gimbal=gimbal,
        camera=camera,
    )


class KlvTelemetryDecoder:
    """Successive packets to samples; a packet's omitted tags keep the values of earlier packets."""

    def __init__(self, asset: str) -> None:
        self.asset = asset
        self._state = UasLocalSet()
        self.problems: list[Problem] = []

    def push(self, ls: UasLocalSet, *, offset: int | None = None) -> Telemetry | None:
        """The sample this packet completes, or None (with a problem recorded) when it cannot."""
        time_us = ls.precision_time_us if "precision_time_us" in ls.present else None
        self._state = ls.merged_onto(self._state)
        try:
            if time_us is None:
                raise ProtocolError("packet has no precision time stamp (tag 2)", offset=offset, fmt="klv")
            return local_set_to_telemetry(self._state, self.asset, offset=offset)
        except ProtocolError as exc:
            self.problems.append(exc.to_problem())
            return None


def telemetry_to_local_set(
    sample: Telemetry,
    *,
    slant_range_m: float | None = None,
    frame_center: GeoPosition | None = None,
) -> UasLocalSet:
    """The ST 0601 content of a sample (for the simulator); the altitudes must be MSL."""
    for pos in (sample.position, frame_center):
        if pos is not None and pos.alt_ref is not AltitudeReference.MSL:
            raise ValueError(f"ST 0601 altitudes are MSL; got an altitude above {pos.alt_ref.value}")
    platform = sample.platform
    # ST 0601 sensor angles are relative to the platform: without its attitude they cannot be written.
    gimbal = None if sample.gimbal is None or platform is None else gimbal_in_platform(platform, sample.gimbal)
    camera = sample.camera
    return UasLocalSet(
        precision_time_us=to_unix_us(sample.sample_time),
        platform_heading_deg=None if platform is None else platform.yaw_deg,
        platform_pitch_deg=None if platform is None else platform.pitch_deg,
        platform_roll_deg=None if platform is None else platform.roll_deg,
        sensor_lat_deg=sample.position.lat,
        sensor_lon_deg=sample.position.lon,
        sensor_true_alt_m=sample.position.alt_m,
        sensor_hfov_deg=None if camera is None else camera.hfov_deg,
        sensor_vfov_deg=None if camera is None else camera.vfov_deg,
        sensor_rel_azimuth_deg=None if gimbal is None else gimbal.yaw_deg,
        sensor_rel_elevation_deg=None if gimbal is None else gimbal.pitch_deg,
        sensor_rel_roll_deg=None if gimbal is None else gimbal.roll_deg,
        slant_range_m=slant_range_m,
        frame_center_lat_deg=None if frame_center is None else frame_center.lat,
        frame_center_lon_deg=None if frame_center is None else frame_center.lon,
        frame_center_elevation_m=None if frame_center is None else frame_center.alt_m,
        ls_version=LS_VERSION,
    )
