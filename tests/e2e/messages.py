"""Contract messages the browser tests and bench/e2e.py publish: an asset, its pose, fixes, tracks, detections."""

from __future__ import annotations

from datetime import datetime

from shared.contracts.assets import AssetKind, AssetStatus, Availability, CameraInfo, StreamState
from shared.contracts.base import utc_now
from shared.contracts.common import (
    AltitudeReference,
    AngleFrame,
    Attitude,
    BBox,
    CameraState,
    GeoPosition,
    GimbalAttitude,
    ObjectClass,
    Pose,
    UtmPosition,
)
from shared.contracts.detections import Detection, Detections
from shared.contracts.frames import FrameRef, PoseQuality
from shared.contracts.localization import FixSource, LocalizedObject, Uncertainty
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.contracts.tracks import TrackerKind, TrackState, TrackUpdate

HOME = (37.9420, 23.6460)
FRAME_W, FRAME_H = 1280, 720


def pose(lat: float = HOME[0], lon: float = HOME[1], yaw: float = 45.0) -> Pose:
    """A UAV 120 m above home looking 50 degrees down along its heading."""
    return Pose(
        position=GeoPosition(lat=lat, lon=lon, alt_m=120.0, alt_ref=AltitudeReference.HOME),
        platform=Attitude(yaw_deg=yaw, pitch_deg=0.0, roll_deg=0.0),
        gimbal=GimbalAttitude(yaw_deg=0.0, pitch_deg=-50.0, roll_deg=0.0, frame=AngleFrame.PLATFORM),
        camera=CameraState(zoom=1.0, hfov_deg=60.0, vfov_deg=36.0),
    )


def status(asset: str, camera: str, whep_url: str | None, state: Availability = Availability.ONLINE) -> AssetStatus:
    """An asset's retained status with one camera (1280x720) and its WHEP endpoint."""
    cams = [CameraInfo(camera=camera, width=FRAME_W, height=FRAME_H, stream=StreamState.OK, whep_url=whep_url)]
    return AssetStatus(
        asset=asset,
        kind=AssetKind.UAV,
        state=state,
        cameras=cams,
        last_telemetry=utc_now(),
        reason=None if state is Availability.ONLINE else "connection lost",
    )


def telemetry(asset: str, yaw: float = 45.0) -> Telemetry:
    """A telemetry sample at home."""
    p = pose(yaw=yaw)
    return Telemetry(
        asset=asset,
        sample_time=utc_now(),
        source=TelemetrySource.SIM,
        position=p.position,
        platform=p.platform,
        gimbal=p.gimbal,
        camera=p.camera,
    )


def fix(
    asset: str,
    camera: str,
    object_id: str,
    lat: float,
    lon: float,
    *,
    label: ObjectClass = ObjectClass.PERSON,
    seq: int = 0,
    capture_time: datetime | None = None,
    speed: float | None = None,
    heading: float | None = None,
) -> LocalizedObject:
    """A localized detection of a multi-object track (``object_id``) with a 6 m x 3 m error ellipse."""
    return LocalizedObject(
        source=FixSource.DETECTION,
        object_id=object_id,
        tracked=True,
        asset=asset,
        camera=camera,
        frame_seq=seq,
        capture_time=capture_time or utc_now(),
        label=label,
        score=0.87,
        box=BBox(x1=600, y1=300, x2=660, y2=420),
        position=GeoPosition(lat=lat, lon=lon, alt_m=0.0),
        utm=UtmPosition(zone=34, hemisphere="N", easting=733_000.0, northing=4_202_000.0, epsg=32634),
        uncertainty=Uncertainty(
            ce90_m=6.4, le90_m=2.0, ellipse_major_m=6.0, ellipse_minor_m=3.0, ellipse_azimuth_deg=30.0
        ),
        speed_mps=speed,
        heading_deg=heading,
    )


def frame(asset: str, camera: str, seq: int, capture_time: datetime | None = None) -> FrameRef:
    """The reference of one analysis frame with its pose."""
    return FrameRef(
        asset=asset,
        camera=camera,
        seq=seq,
        capture_time=capture_time or utc_now(),
        width=FRAME_W,
        height=FRAME_H,
        pose=pose(),
        pose_quality=PoseQuality.INTERPOLATED,
    )


def track(asset: str, camera: str, track_id: str, seq: int, box: BBox, command_id: str | None = None) -> TrackUpdate:
    """A tracking update of one frame."""
    return TrackUpdate(
        track_id=track_id,
        frame=frame(asset, camera, seq),
        tracker=TrackerKind.CSRT,
        state=TrackState.TRACKING,
        box=box,
        confidence=0.9,
        command_id=command_id,
    )


def detections(asset: str, camera: str, seq: int, capture_time: datetime | None = None) -> Detections:
    """Two detections of one frame."""
    return Detections(
        frame=frame(asset, camera, seq, capture_time),
        detector="e2e",
        detections=[
            Detection(box=BBox(x1=100, y1=100, x2=180, y2=260), label=ObjectClass.PERSON, score=0.9),
            Detection(box=BBox(x1=700, y1=400, x2=900, y2=520), label=ObjectClass.VEHICLE, score=0.8),
        ],
    )
