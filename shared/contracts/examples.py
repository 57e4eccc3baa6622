"""One valid, deterministic example of every payload: used by the docs, the schemas test and fuzzing."""

from __future__ import annotations

from datetime import UTC, datetime

from shared.contracts.assets import (
    AssetKind,
    AssetStatus,
    Availability,
    CameraInfo,
    ServiceAvailability,
    ServiceStatus,
    StreamState,
)
from shared.contracts.base import Message
from shared.contracts.commands import (
    AckStatus,
    CommandAck,
    GeoTarget,
    PointCommand,
    TrackStartCommand,
    TrackStopCommand,
    ZoomCommand,
)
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
    VelocityNED,
)
from shared.contracts.deadletter import DeadLetter
from shared.contracts.detections import Detection, Detections
from shared.contracts.events import (
    Alert,
    AlertKind,
    ClassVote,
    EventPhase,
    ObjectEvent,
    Severity,
    Sighting,
    TrajectoryPoint,
)
from shared.contracts.frames import FrameHeader, FrameRef, PoseQuality
from shared.contracts.localization import FixSource, LocalizedObject, Uncertainty
from shared.contracts.recordings import RecordingSegment, RecordingState, SegmentChange
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.contracts.topics import CommandKind, TopicKind
from shared.contracts.tracks import TrackerKind, TrackState, TrackUpdate
from shared.contracts.usv import LidarScanHeader, Obstacle, ObstacleReport, ObstacleSize

T0 = datetime(2026, 6, 1, 12, 0, 0, tzinfo=UTC)
ASSET = "uav1"
CAMERA = "rgb"

POSE = Pose(
    position=GeoPosition(lat=37.9420, lon=23.6460, alt_m=135.2, alt_ref=AltitudeReference.ELLIPSOID),
    platform=Attitude(yaw_deg=87.5, pitch_deg=-2.1, roll_deg=0.8),
    gimbal=GimbalAttitude(yaw_deg=0.0, pitch_deg=-45.0, roll_deg=0.0, frame=AngleFrame.PLATFORM),
    camera=CameraState(zoom=1.0, hfov_deg=69.0, vfov_deg=42.0),
    velocity=VelocityNED(north=0.4, east=9.8, down=0.0),
)
FRAME = FrameRef(
    asset=ASSET,
    camera=CAMERA,
    seq=1042,
    capture_time=T0,
    width=1280,
    height=720,
    channels=3,
    pose=POSE,
    pose_quality=PoseQuality.INTERPOLATED,
    pose_age_s=0.02,
    calibration="uav1-rgb-2026-05",
)
BOX = BBox(x1=612.0, y1=340.0, x2=640.0, y2=398.0)


def _ids(prefix: str) -> dict[str, object]:
    return {"id": f"example-{prefix}", "timestamp": T0}


EXAMPLES: dict[TopicKind, Message] = {
    TopicKind.SERVICE_AVAILABILITY: ServiceAvailability(
        **_ids("availability"), service="detection", instance="0", state=Availability.ONLINE
    ),
    TopicKind.SERVICE_STATUS: ServiceStatus(
        **_ids("service-status"),
        service="localization",
        instance="0",
        processed=1200,
        dropped_stale=35,
        lag_s=0.42,
        budget_s=5.0,
        interval_s=5.0,
    ),
    TopicKind.ASSET_STATUS: AssetStatus(
        **_ids("status"),
        asset=ASSET,
        kind=AssetKind.UAV,
        state=Availability.ONLINE,
        cameras=[
            CameraInfo(camera=CAMERA, width=1280, height=720, stream=StreamState.OK, recording=RecordingState.RECORDING)
        ],
        last_telemetry=T0,
    ),
    TopicKind.TELEMETRY: Telemetry(
        **_ids("telemetry"),
        asset=ASSET,
        sample_time=T0,
        source=TelemetrySource.MAVLINK,
        position=POSE.position,
        platform=POSE.platform,
        gimbal=POSE.gimbal,
        camera=POSE.camera,
        velocity=POSE.velocity,
    ),
    TopicKind.FRAMES: FrameHeader(**_ids("frame"), frame=FRAME),
    TopicKind.DETECTIONS: Detections(
        **_ids("detections"),
        frame=FRAME,
        detector="inus-rgb",
        detections=[
            Detection(
                box=BOX, label=ObjectClass.PERSON, class_name="person", score=0.91, track_id="uav1.rgb.tq3k8w1f2a-m17"
            )
        ],
        inference_ms=21.5,
    ),
    TopicKind.TRACKED: Detections(
        **_ids("tracked"),
        frame=FRAME,
        detector="inus-rgb",
        detections=[
            Detection(
                box=BOX, label=ObjectClass.PERSON, class_name="person", score=0.91, track_id="uav1.rgb.tq3k8w1f2a-m17"
            )
        ],
        inference_ms=21.5,
    ),
    TopicKind.TRACKS: TrackUpdate(
        **_ids("track"),
        track_id="s3",
        frame=FRAME,
        tracker=TrackerKind.CSRT,
        label=ObjectClass.VEHICLE,
        state=TrackState.TRACKING,
        box=BOX,
        confidence=0.8,
        command_id="example-track-start",
    ),
    TopicKind.LOCALIZED: LocalizedObject(
        **_ids("localized"),
        source=FixSource.DETECTION,
        object_id="uav1.rgb.tq3k8w1f2a-m17",
        tracked=True,
        asset=ASSET,
        camera=CAMERA,
        frame_seq=1042,
        capture_time=T0,
        label=ObjectClass.PERSON,
        score=0.91,
        box=BOX,
        position=GeoPosition(lat=37.94215, lon=23.64731, alt_m=36.0),
        utm=UtmPosition(zone=34, hemisphere="N", easting=733951.2, northing=4202774.9, epsg=32634),
        uncertainty=Uncertainty(
            ce90_m=3.1, le90_m=0.5, ellipse_major_m=1.6, ellipse_minor_m=1.1, ellipse_azimuth_deg=87.0
        ),
        speed_mps=1.4,
        heading_deg=212.0,
    ),
    TopicKind.COMMAND_ACK: CommandAck(
        **_ids("ack"),
        command_id="example-zoom",
        kind=CommandKind.ZOOM,
        asset=ASSET,
        camera=CAMERA,
        status=AckStatus.DONE,
        handled_by="ingest",
    ),
    TopicKind.LIDAR_SCANS: LidarScanHeader(
        **_ids("scan"),
        asset="usv1",
        sensor="lidar",
        seq=311,
        capture_time=T0,
        pose=Pose(
            position=GeoPosition(lat=37.9401, lon=23.6302, alt_m=36.1),
            platform=Attitude(yaw_deg=45.0, pitch_deg=0.5, roll_deg=-1.2),
        ),
        sensor_height_m=1.2,
        n_points=28_000,
        fields="xyzi",
    ),
    TopicKind.OBSTACLES: ObstacleReport(
        **_ids("obstacles"),
        group="harbour",
        capture_time=T0,
        usvs=["usv1", "usv2"],
        obstacles=[
            Obstacle(
                obstacle_id="o5",
                position=GeoPosition(lat=37.9410, lon=23.6311, alt_m=36.0),
                size=ObstacleSize(length_m=6.2, width_m=2.3, height_m=1.5),
                heading_deg=120.0,
                seen_by=["usv1", "usv2"],
                confidence=0.93,
                n_points=412,
            )
        ],
        processing_ms=19.0,
    ),
    TopicKind.OBJECT_EVENTS: ObjectEvent(
        **_ids("object-event"),
        event_id="5f0c2a9e41d84b7c9a3e2d1f6b8c7a90",
        phase=EventPhase.UPDATE,
        object_id="uav1.rgb.tq3k8w1f2a-m17",
        asset=ASSET,
        camera=CAMERA,
        label=ObjectClass.PERSON,
        votes=[ClassVote(label=ObjectClass.PERSON, votes=41), ClassVote(label=ObjectClass.VEHICLE, votes=2)],
        first_seen=T0,
        last_seen=datetime(2026, 6, 1, 12, 0, 8, 400000, tzinfo=UTC),
        fixes=43,
        best_score=0.93,
        best_frame_seq=1050,
        sightings=[Sighting(asset=ASSET, camera=CAMERA)],
        position=GeoPosition(lat=37.94209, lon=23.64725, alt_m=36.0),
        ce90_m=3.1,
        le90_m=0.5,
        speed_mps=1.4,
        heading_deg=212.0,
        trajectory=[
            TrajectoryPoint(time=T0, lat=37.94215, lon=23.64731, ce90_m=3.1),
            TrajectoryPoint(time=datetime(2026, 6, 1, 12, 0, 8, tzinfo=UTC), lat=37.94209, lon=23.64725, ce90_m=3.1),
        ],
        zones=["pier"],
    ),
    TopicKind.ALERTS: Alert(
        **_ids("alert"),
        kind=AlertKind.ZONE_ENTRY,
        severity=Severity.WARNING,
        message="person entered zone pier",
        raised_at=datetime(2026, 6, 1, 12, 0, 8, tzinfo=UTC),
        event_id="5f0c2a9e41d84b7c9a3e2d1f6b8c7a90",
        zone_id="pier",
        asset=ASSET,
        label=ObjectClass.PERSON,
        position=GeoPosition(lat=37.94209, lon=23.64725, alt_m=36.0),
    ),
    TopicKind.DEAD_LETTER: DeadLetter(
        **_ids("deadletter"),
        service="detection",
        topic="inus/v1/assets/uav1/cameras/rgb/frames",
        reason="not an INUS frame message (bad magic)",
        payload_size=5,
        payload_head_b64="aGVsbG8=",
    ),
    TopicKind.RECORDINGS: RecordingSegment(
        **_ids("recording"),
        asset=ASSET,
        camera=CAMERA,
        change=SegmentChange.CLOSED,
        path="uav1/rgb/20260601/20260601T120000000Z-20260601T120010000Z.ts",
        start=T0,
        end=datetime(2026, 6, 1, 12, 0, 10, tzinfo=UTC),
        frames=300,
        klv_units=300,
        bytes=3_145_728,
        url="http://127.0.0.1:8889/recordings/uav1/rgb/20260601/20260601T120000000Z-20260601T120010000Z.ts",
    ),
}

COMMAND_EXAMPLES: dict[CommandKind, Message] = {
    CommandKind.ZOOM: ZoomCommand(**_ids("zoom"), asset=ASSET, camera=CAMERA, issued_by="officer1", zoom=4.0),
    CommandKind.POINT: PointCommand(
        **_ids("point"), asset=ASSET, camera=CAMERA, issued_by="officer1", location=GeoTarget(lat=37.943, lon=23.647)
    ),
    CommandKind.TRACK_START: TrackStartCommand(
        **_ids("track-start"),
        asset=ASSET,
        camera=CAMERA,
        issued_by="officer1",
        box=BOX,
        frame_seq=1042,
        tracker=TrackerKind.CSRT,
        label=ObjectClass.VEHICLE,
    ),
    CommandKind.TRACK_STOP: TrackStopCommand(
        **_ids("track-stop"), asset=ASSET, camera=CAMERA, issued_by="officer1", track_id="s3"
    ),
}
