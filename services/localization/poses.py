"""A frame's pose (contract) as the geometry library's camera pose: ellipsoidal height, camera-to-NED rotation."""

from __future__ import annotations

import logging

from services.localization.config import CameraSettings, LocalizationSettings
from shared.contracts.common import AltitudeReference, AngleFrame, Pose
from shared.contracts.frames import FrameRef, PoseQuality
from shared.geometry.projection import CameraPose
from shared.geometry.rotation import Attitude, GimbalFrame

logger = logging.getLogger(__name__)

USABLE = frozenset({PoseQuality.INTERPOLATED, PoseQuality.EXTRAPOLATED, PoseQuality.FIXED})
"""Pose qualities a fix is computed from; MISSING and STALE frames get none."""
LEVEL = Attitude(0.0, 0.0, 0.0)
_GIMBAL_FRAMES: dict[AngleFrame, GimbalFrame] = {AngleFrame.PLATFORM: "platform", AngleFrame.EARTH: "earth"}


class UnusablePose(ValueError):
    """A pose that cannot be turned into a camera pose with what is configured."""


def has_pose(frame: FrameRef) -> bool:
    """Whether the frame carries a pose good enough to localize from."""
    return frame.pose is not None and frame.pose_quality in USABLE


def ellipsoidal_height(pose: Pose, asset: str, settings: LocalizationSettings) -> float:
    """The platform's height above the WGS84 ellipsoid, converting MSL and home-relative altitudes."""
    position = pose.position
    if position.alt_ref is AltitudeReference.ELLIPSOID:
        return position.alt_m
    if position.alt_ref is AltitudeReference.MSL:
        if settings.geoid_undulation_m is None:
            raise UnusablePose("pose altitude is above mean sea level and no geoid_undulation_m is configured")
        return position.alt_m + settings.geoid_undulation_m
    home = settings.homes.get(asset)
    if home is None:
        raise UnusablePose(f"pose altitude is relative to home and no home height is configured for {asset}")
    return home + position.alt_m


def camera_pose(frame: FrameRef, settings: LocalizationSettings) -> CameraPose:
    """The projection centre and camera-to-NED rotation of the frame; raises :class:`UnusablePose`."""
    pose = frame.pose
    if pose is None:
        raise UnusablePose("frame has no pose")
    camera = settings.camera(frame.asset, frame.camera)
    h = ellipsoidal_height(pose, frame.asset, settings)
    gimbal, gimbal_frame = _gimbal(pose, camera)
    if pose.platform is not None:
        platform = Attitude(pose.platform.yaw_deg, pose.platform.pitch_deg, pose.platform.roll_deg)
    elif gimbal_frame == "earth" and camera.lever_arm_frd_m is None:
        platform = LEVEL  # an earth-referenced gimbal needs no platform attitude
    else:
        raise UnusablePose("pose has no platform attitude, and the camera's pointing depends on it")
    return CameraPose.from_platform(
        pose.position.lat, pose.position.lon, h, platform, gimbal, gimbal_frame, camera.lever_arm_frd_m
    )


def _gimbal(pose: Pose, camera: CameraSettings) -> tuple[Attitude, GimbalFrame]:
    if pose.gimbal is not None:
        g = pose.gimbal
        return Attitude(g.yaw_deg, g.pitch_deg, g.roll_deg), _GIMBAL_FRAMES[g.frame]
    if camera.mount is None:
        raise UnusablePose("pose has no gimbal attitude and the camera has no configured mount angles")
    m = camera.mount
    return Attitude(m.yaw_deg, m.pitch_deg, m.roll_deg), "platform"


def velocity_ned(pose: Pose) -> tuple[float, float, float]:
    """The platform velocity (north, east, down), zero when not reported."""
    v = pose.velocity
    return (0.0, 0.0, 0.0) if v is None else (v.north, v.east, v.down)
