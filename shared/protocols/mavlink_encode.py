"""MAVLink 2 (common dialect) encoders for the telemetry a vehicle sends, built with pymavlink."""

from __future__ import annotations

import logging
import math

from pymavlink.dialects.v20 import common as mavlink2

from shared.contracts.common import AltitudeReference
from shared.contracts.telemetry import Telemetry
from shared.protocols.mavlink_framing import MavlinkPacker
from shared.protocols.rotations import gimbal_in_earth, quat_from_ypr, wrap_deg

logger = logging.getLogger(__name__)

AUTOPILOT = mavlink2.MAV_COMP_ID_AUTOPILOT1
GIMBAL = mavlink2.MAV_COMP_ID_GIMBAL
CAMERA = mavlink2.MAV_COMP_ID_CAMERA
INT32_MAX = 2**31 - 1
UINT16_MAX = 2**16 - 1
_NAN = math.nan


def _deg_e7(value: float) -> int:
    return round(value * 1e7)


def _cm_s(value: float) -> int:
    return max(-32768, min(32767, round(value * 100.0)))


class MavlinkEncoder:
    """The frames of one vehicle (system id) with its autopilot, gimbal and camera components.

    ``packer``: share one with whatever else the vehicle sends (heartbeats, acks), so that each component
    keeps one sequence counter.
    """

    def __init__(self, system_id: int = 1, packer: MavlinkPacker | None = None) -> None:
        self._packer = packer if packer is not None else MavlinkPacker(system_id)

    def global_position_int(
        self,
        time_boot_ms: int,
        *,
        lat_deg: float,
        lon_deg: float,
        alt_msl_m: float,
        relative_alt_m: float,
        velocity_ned: tuple[float, float, float] = (0.0, 0.0, 0.0),
        heading_deg: float | None = None,
    ) -> bytes:
        """GLOBAL_POSITION_INT: position (alt above MSL, relative_alt above home) and ground speed."""
        north, east, down = velocity_ned
        hdg = UINT16_MAX if heading_deg is None else round((heading_deg % 360.0) * 100) % 36000
        return self._packer.pack(
            AUTOPILOT,
            lambda link: link.global_position_int_encode(
                time_boot_ms,
                _deg_e7(lat_deg),
                _deg_e7(lon_deg),
                round(alt_msl_m * 1000),
                round(relative_alt_m * 1000),
                _cm_s(north),
                _cm_s(east),
                _cm_s(down),
                hdg,
            ),
        )

    def attitude(
        self,
        time_boot_ms: int,
        *,
        yaw_deg: float,
        pitch_deg: float,
        roll_deg: float,
        rates_deg_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> bytes:
        """ATTITUDE: roll, pitch, yaw (rad, yaw in -pi..pi) and body rates."""
        rollspeed, pitchspeed, yawspeed = (math.radians(r) for r in rates_deg_s)
        return self._packer.pack(
            AUTOPILOT,
            lambda link: link.attitude_encode(
                time_boot_ms,
                math.radians(roll_deg),
                math.radians(pitch_deg),
                math.radians(wrap_deg(yaw_deg)),
                rollspeed,
                pitchspeed,
                yawspeed,
            ),
        )

    def gimbal_device_attitude_status(
        self,
        time_boot_ms: int,
        *,
        yaw_deg: float,
        pitch_deg: float,
        roll_deg: float,
        earth_frame: bool,
        vehicle_heading_deg: float | None = None,
    ) -> bytes:
        """GIMBAL_DEVICE_ATTITUDE_STATUS with the frame flag set explicitly.

        ``earth_frame``: yaw from true north; otherwise yaw from the vehicle heading. Pitch and roll
        are from the local level either way (gimbal protocol v2). ``vehicle_heading_deg`` fills
        delta_yaw, which relates the two frames (NaN when not given).
        """
        flags = mavlink2.GIMBAL_DEVICE_FLAGS_ROLL_LOCK | mavlink2.GIMBAL_DEVICE_FLAGS_PITCH_LOCK
        if earth_frame:
            flags |= mavlink2.GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME | mavlink2.GIMBAL_DEVICE_FLAGS_YAW_LOCK
        else:
            flags |= mavlink2.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME
        q = quat_from_ypr(yaw_deg, pitch_deg, roll_deg)
        delta = _NAN if vehicle_heading_deg is None else math.radians(wrap_deg(vehicle_heading_deg))
        return self._packer.pack(
            GIMBAL,
            lambda link: link.gimbal_device_attitude_status_encode(
                0, 0, time_boot_ms, flags, list(q), _NAN, _NAN, _NAN, 0, delta, _NAN, 0
            ),
        )

    def camera_fov_status(
        self,
        time_boot_ms: int,
        *,
        hfov_deg: float | None,
        vfov_deg: float | None,
        camera_position: tuple[float, float, float] | None = None,
        image_center: tuple[float, float, float] | None = None,
        orientation_earth_deg: tuple[float, float, float] | None = None,
    ) -> bytes:
        """CAMERA_FOV_STATUS: fields of view; positions as (lat, lon, alt MSL m); orientation as earth-frame
        (yaw, pitch, roll). What is not given is sent as "unknown" (INT32_MAX, NaN)."""
        lat_c, lon_c, alt_c = _int_position(camera_position)
        lat_i, lon_i, alt_i = _int_position(image_center)
        q = [_NAN] * 4 if orientation_earth_deg is None else list(quat_from_ypr(*orientation_earth_deg))
        hfov = _NAN if hfov_deg is None else hfov_deg
        vfov = _NAN if vfov_deg is None else vfov_deg
        return self._packer.pack(
            CAMERA,
            lambda link: link.camera_fov_status_encode(
                time_boot_ms, lat_c, lon_c, alt_c, lat_i, lon_i, alt_i, q, hfov, vfov, 0
            ),
        )

    def system_time(self, time_boot_ms: int, *, time_unix_us: int) -> bytes:
        """SYSTEM_TIME: ties the autopilot's boot clock to UTC."""
        return self._packer.pack(AUTOPILOT, lambda link: link.system_time_encode(time_unix_us, time_boot_ms))

    def telemetry_frames(
        self, sample: Telemetry, time_boot_ms: int, *, home_alt_msl_m: float | None = None
    ) -> list[bytes]:
        """The frames a vehicle would send for one normalized sample (altitude must be MSL).

        ATTITUDE, gimbal and camera first, GLOBAL_POSITION_INT last (it closes a sample in the decoder).
        The gimbal goes out in the earth frame; ``home_alt_msl_m`` gives relative_alt (0 when unknown).
        """
        if sample.position.alt_ref is not AltitudeReference.MSL:
            raise ValueError(f"GLOBAL_POSITION_INT altitude is MSL; got one above {sample.position.alt_ref.value}")
        platform = sample.platform
        if platform is None:
            raise ValueError("ATTITUDE needs the platform attitude, which this sample does not report")
        velocity = sample.velocity
        frames = [
            self.attitude(
                time_boot_ms,
                yaw_deg=platform.yaw_deg,
                pitch_deg=platform.pitch_deg,
                roll_deg=platform.roll_deg,
            )
        ]
        if sample.gimbal is not None:
            earth = gimbal_in_earth(platform, sample.gimbal)
            frames.append(
                self.gimbal_device_attitude_status(
                    time_boot_ms,
                    yaw_deg=earth.yaw_deg,
                    pitch_deg=earth.pitch_deg,
                    roll_deg=earth.roll_deg,
                    earth_frame=True,
                    vehicle_heading_deg=platform.yaw_deg,
                )
            )
        if sample.camera is not None:
            frames.append(
                self.camera_fov_status(time_boot_ms, hfov_deg=sample.camera.hfov_deg, vfov_deg=sample.camera.vfov_deg)
            )
        frames.append(
            self.global_position_int(
                time_boot_ms,
                lat_deg=sample.position.lat,
                lon_deg=sample.position.lon,
                alt_msl_m=sample.position.alt_m,
                relative_alt_m=0.0 if home_alt_msl_m is None else sample.position.alt_m - home_alt_msl_m,
                velocity_ned=(0.0, 0.0, 0.0) if velocity is None else (velocity.north, velocity.east, velocity.down),
                heading_deg=platform.yaw_deg,
            )
        )
        return frames


def _int_position(position: tuple[float, float, float] | None) -> tuple[int, int, int]:
    if position is None:
        return INT32_MAX, INT32_MAX, INT32_MAX
    lat, lon, alt = position
    return _deg_e7(lat), _deg_e7(lon), round(alt * 1000)
