"""MAVLink 2 commands the platform sends to a real autopilot: region of interest and gimbal pitch/yaw."""

from __future__ import annotations

import logging
import math

from pymavlink.dialects.v20 import common as mavlink2

from shared.contracts.common import AltitudeReference
from shared.protocols.mavlink_framing import MavlinkPacker

logger = logging.getLogger(__name__)

GCS_SYSTEM = 255
GCS_COMPONENT = mavlink2.MAV_COMP_ID_MISSIONPLANNER
_NAN = math.nan
_FRAMES = {
    AltitudeReference.MSL: mavlink2.MAV_FRAME_GLOBAL,
    AltitudeReference.HOME: mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT,
}


class MavlinkCommandEncoder:
    """Frames of commands from the platform, acting as a ground station (system 255 by default)."""

    def __init__(self, system_id: int = GCS_SYSTEM, component_id: int = GCS_COMPONENT) -> None:
        self._packer = MavlinkPacker(system_id)
        self._component = component_id

    def set_roi_location_int(
        self,
        target_system: int,
        target_component: int,
        *,
        lat_deg: float,
        lon_deg: float,
        alt_m: float,
        alt_ref: AltitudeReference,
        gimbal_device_id: int = 0,
    ) -> bytes:
        """COMMAND_INT MAV_CMD_DO_SET_ROI_LOCATION; the frame carries the altitude reference (MSL or home)."""
        frame = _FRAMES.get(alt_ref)
        if frame is None:
            raise ValueError("MAVLink global frames take altitudes above MSL or home, not the ellipsoid")
        return self._packer.pack(
            self._component,
            lambda link: link.command_int_encode(
                target_system,
                target_component,
                frame,
                mavlink2.MAV_CMD_DO_SET_ROI_LOCATION,
                0,
                0,
                float(gimbal_device_id),
                _NAN,
                _NAN,
                _NAN,
                round(lat_deg * 1e7),
                round(lon_deg * 1e7),
                alt_m,
            ),
        )

    def set_roi_location_long(
        self,
        target_system: int,
        target_component: int,
        *,
        lat_deg: float,
        lon_deg: float,
        alt_m: float,
        gimbal_device_id: int = 0,
    ) -> bytes:
        """COMMAND_LONG MAV_CMD_DO_SET_ROI_LOCATION (float lat/lon; the autopilot decides the altitude frame)."""
        return self._packer.pack(
            self._component,
            lambda link: link.command_long_encode(
                target_system,
                target_component,
                mavlink2.MAV_CMD_DO_SET_ROI_LOCATION,
                0,
                float(gimbal_device_id),
                _NAN,
                _NAN,
                _NAN,
                lat_deg,
                lon_deg,
                alt_m,
            ),
        )

    def gimbal_manager_set_pitchyaw(
        self,
        target_system: int,
        target_component: int,
        *,
        pitch_deg: float,
        yaw_deg: float,
        yaw_in_earth_frame: bool,
        gimbal_device_id: int = 0,
    ) -> bytes:
        """GIMBAL_MANAGER_SET_PITCHYAW: pitch from the horizon (up positive), yaw from north or the heading."""
        if yaw_in_earth_frame:
            flags = mavlink2.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME | mavlink2.GIMBAL_MANAGER_FLAGS_YAW_LOCK
        else:
            flags = mavlink2.GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME
        return self._packer.pack(
            self._component,
            lambda link: link.gimbal_manager_set_pitchyaw_encode(
                target_system,
                target_component,
                flags,
                gimbal_device_id,
                math.radians(pitch_deg),
                math.radians(yaw_deg),
                _NAN,
                _NAN,
            ),
        )
