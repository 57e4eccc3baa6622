"""Commands to a real autopilot over UDP: point the gimbal (ROI or pitch/yaw) and set the camera zoom."""

from __future__ import annotations

import logging
import math
import socket
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink2

from services.ingest.assets import Autopilot
from shared.contracts.common import AltitudeReference
from shared.protocols.mavlink_commands import GCS_COMPONENT, GCS_SYSTEM, MavlinkCommandEncoder
from shared.protocols.mavlink_framing import MavlinkPacker
from shared.protocols.rotations import wrap_deg

logger = logging.getLogger(__name__)

SendTo = Callable[[bytes, tuple[str, int]], None]
_NAN = math.nan


def set_camera_zoom(packer: MavlinkPacker, target_system: int, target_component: int, percent: float) -> bytes:
    """COMMAND_LONG MAV_CMD_SET_CAMERA_ZOOM with ZOOM_TYPE_RANGE: percent of the zoom range (0 widest)."""
    value = min(max(percent, 0.0), 100.0)
    return packer.pack(
        GCS_COMPONENT,
        lambda link: link.command_long_encode(
            target_system,
            target_component,
            mavlink2.MAV_CMD_SET_CAMERA_ZOOM,
            0,
            float(mavlink2.ZOOM_TYPE_RANGE),
            value,
            _NAN,
            _NAN,
            _NAN,
            _NAN,
            _NAN,
        ),
    )


class AutopilotLink:
    """Sends MAVLink commands to one asset's autopilot (from its telemetry socket when it has one)."""

    def __init__(self, cfg: Autopilot, send: SendTo | None = None) -> None:
        self.cfg = cfg
        self._encoder = MavlinkCommandEncoder()
        self._packer = MavlinkPacker(GCS_SYSTEM)
        self._own: socket.socket | None = None
        if send is None:
            own = self._own = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

            def send(data: bytes, address: tuple[str, int]) -> None:
                own.sendto(data, address)

        self._send: SendTo = send

    @property
    def address(self) -> tuple[str, int]:
        """Where the commands go."""
        return (self.cfg.host, self.cfg.port)

    def _out(self, frame: bytes) -> None:
        self._send(frame, self.address)

    def pitch_yaw(self, pitch_deg: float, yaw_deg: float, gimbal_device_id: int) -> None:
        """GIMBAL_MANAGER_SET_PITCHYAW with the yaw from true north (earth frame, locked)."""
        self._out(
            self._encoder.gimbal_manager_set_pitchyaw(
                self.cfg.system_id,
                self.cfg.component_id,
                pitch_deg=pitch_deg,
                yaw_deg=wrap_deg(yaw_deg),
                yaw_in_earth_frame=True,
                gimbal_device_id=gimbal_device_id,
            )
        )

    def roi(self, lat: float, lon: float, alt_msl_m: float, gimbal_device_id: int) -> None:
        """COMMAND_INT MAV_CMD_DO_SET_ROI_LOCATION with the altitude above mean sea level."""
        self._out(
            self._encoder.set_roi_location_int(
                self.cfg.system_id,
                self.cfg.component_id,
                lat_deg=lat,
                lon_deg=lon,
                alt_m=alt_msl_m,
                alt_ref=AltitudeReference.MSL,
                gimbal_device_id=gimbal_device_id,
            )
        )

    def zoom(self, factor: float, max_zoom: float, target_component: int) -> None:
        """Optical zoom: the factor as a share of the camera's range [1, max_zoom]."""
        percent = 0.0 if max_zoom <= 1.0 else (factor - 1.0) / (max_zoom - 1.0) * 100.0
        self._out(set_camera_zoom(self._packer, self.cfg.system_id, target_component, percent))

    def close(self) -> None:
        """Close the link's own socket, if it has one."""
        if self._own is not None:
            self._own.close()
