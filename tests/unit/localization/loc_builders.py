"""Builders for the localization tests: poses, frames, calibration files and boxes projected from the ground."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np

from services.localization.config import EllipsoidGround, LocalizationSettings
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
    VelocityNED,
)
from shared.contracts.detections import Detection, Detections
from shared.contracts.frames import FrameRef, PoseQuality
from shared.contracts.localization import LocalizedObject
from shared.geometry.camera import CalibrationFile, Distortion, Intrinsics, save_calibration
from shared.geometry.geodesy import LocalOrigin, enu_to_geodetic, geodetic_to_enu
from shared.geometry.ground import pixels_to_ground
from shared.geometry.projection import CameraPose, world_to_pixel
from shared.geometry.rotation import Attitude as GeoAttitude
from shared.geometry.surface import EllipsoidHeight

T0 = datetime(2026, 6, 1, 12, 0, 0, tzinfo=UTC)
LAT, LON, GROUND_H = 38.1030, 23.7830, 270.0
WIDTH, HEIGHT = 1280, 720
CALIBRATION_ID = "uav1-rgb-test"
LENS = Intrinsics.from_hfov(WIDTH, HEIGHT, 72.0, Distortion(k1=-0.12, k2=0.05, k3=-0.004, p1=4e-4, p2=-3e-4))


def write_calibration(folder: Path, intrinsics: Intrinsics = LENS, name: str = CALIBRATION_ID) -> Path:
    """Write ``intrinsics`` as ``folder/<name>.json``."""
    path = folder / f"{name}.json"
    save_calibration(path, CalibrationFile.from_intrinsics(intrinsics, camera=name))
    return path


def settings(folder: Path | None = None, **kwargs: object) -> LocalizationSettings:
    """Service settings with flat ground at ``GROUND_H`` and calibrations in ``folder``."""
    values: dict[str, object] = {
        "ground": EllipsoidGround(kind="ellipsoid", height_m=GROUND_H),
        "calibrations_dir": folder,
    }
    values.update(kwargs)
    return LocalizationSettings(**values)  # type: ignore[arg-type]


def pose(
    *,
    h: float = GROUND_H + 100.0,
    platform: tuple[float, float, float] = (35.0, 3.0, -4.0),
    gimbal: tuple[float, float, float] = (10.0, -45.0, 0.0),
    frame: AngleFrame = AngleFrame.EARTH,
    lat: float = LAT,
    lon: float = LON,
    camera: CameraState | None = None,
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> Pose:
    """A contract pose (ellipsoidal altitude) of a UAV camera."""
    return Pose(
        position=GeoPosition(lat=lat, lon=lon, alt_m=h, alt_ref=AltitudeReference.ELLIPSOID),
        platform=Attitude(yaw_deg=platform[0], pitch_deg=platform[1], roll_deg=platform[2]),
        gimbal=GimbalAttitude(yaw_deg=gimbal[0], pitch_deg=gimbal[1], roll_deg=gimbal[2], frame=frame),
        camera=camera,
        velocity=VelocityNED(north=velocity[0], east=velocity[1], down=velocity[2]),
    )


def camera_pose(p: Pose) -> CameraPose:
    """The geometry library's pose of a contract pose (independent of the service's conversion)."""
    assert p.platform is not None and p.gimbal is not None
    return CameraPose.from_platform(
        p.position.lat,
        p.position.lon,
        p.position.alt_m,
        GeoAttitude(p.platform.yaw_deg, p.platform.pitch_deg, p.platform.roll_deg),
        GeoAttitude(p.gimbal.yaw_deg, p.gimbal.pitch_deg, p.gimbal.roll_deg),
        p.gimbal.frame.value,
    )


def frame_ref(
    p: Pose | None,
    *,
    seq: int = 0,
    t: float = 0.0,
    calibration: str | None = CALIBRATION_ID,
    quality: PoseQuality = PoseQuality.INTERPOLATED,
    asset: str = "uav1",
    camera: str = "rgb",
) -> FrameRef:
    """A frame reference carrying ``p``."""
    return FrameRef(
        asset=asset,
        camera=camera,
        seq=seq,
        capture_time=T0 + timedelta(seconds=t),
        width=WIDTH,
        height=HEIGHT,
        pose=p,
        pose_quality=quality,
        calibration=calibration,
    )


def box_at(pixel: tuple[float, float], *, bottom: bool = False, w: float = 12.0, h: float = 20.0) -> BBox:
    """A box (edge coordinates) whose centroid, or bottom centre, is the pixel-centre point ``pixel``."""
    u, v = pixel[0] + 0.5, pixel[1] + 0.5
    if bottom:
        return BBox(x1=u - w / 2, y1=v - h, x2=u + w / 2, y2=v)
    return BBox(x1=u - w / 2, y1=v - h / 2, x2=u + w / 2, y2=v + h / 2)


def ground_points(center_lat: float, center_lon: float, h: float, n: int, spread_m: float, seed: int = 0) -> np.ndarray:
    """``n`` points (lat, lon, h) scattered within ``spread_m`` of a centre, all at ellipsoidal height ``h``."""
    rng = np.random.default_rng(seed)
    enu = np.column_stack([rng.uniform(-spread_m, spread_m, (n, 2)), np.zeros(n)])
    lat, lon, _ = enu_to_geodetic(enu, LocalOrigin(center_lat, center_lon, h))
    return np.column_stack([lat, lon, np.full(n, h)])


def detections(
    frame: FrameRef,
    boxes: list[BBox],
    label: ObjectClass = ObjectClass.UNKNOWN,
    track_ids: list[str | None] | None = None,
    message_id: str | None = None,
) -> Detections:
    """A Detections message with one detection per box."""
    ids = track_ids if track_ids is not None else [None] * len(boxes)
    dets = [Detection(box=b, label=label, score=0.9, track_id=tid) for b, tid in zip(boxes, ids, strict=True)]
    extra = {} if message_id is None else {"id": message_id}
    return Detections(frame=frame, detector="test", detections=dets, **extra)


def visible_ground_points(p: Pose, n: int, surface_h: float = GROUND_H, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(points (K, 3), pixels (K, 2)): ground points around the image centre's ground point that are in view."""
    cam = camera_pose(p)
    centre = pixels_to_ground(cam, LENS, [[LENS.cx, LENS.cy]], EllipsoidHeight(surface_h))
    assert centre.valid[0]
    pts = ground_points(float(centre.lat[0]), float(centre.lon[0]), surface_h, n, 0.25 * float(centre.range_m[0]), seed)
    px, ok = world_to_pixel(cam, LENS, pts[:, 0], pts[:, 1], pts[:, 2])
    ok &= LENS.in_image(px)
    return pts[ok], px[ok]


def distances_m(objects: list[LocalizedObject], truth: np.ndarray) -> np.ndarray:
    """3-D distance (m) of each localized object from its true point (lat, lon, h)."""
    out = []
    for obj, (lat, lon, h) in zip(objects, truth, strict=True):
        enu = geodetic_to_enu(obj.position.lat, obj.position.lon, obj.position.alt_m, LocalOrigin(lat, lon, h))
        out.append(float(np.linalg.norm(enu[0])))
    return np.array(out)


def object_box(
    cam: CameraPose,
    intrinsics: Intrinsics,
    centre: tuple[float, float, float],
    size: tuple[float, float, float],
    yaw_deg: float = 0.0,
) -> BBox | None:
    """Image box (edge coordinates) of an upright cuboid (length, width, height) standing on ``centre``.

    ``yaw_deg`` turns its length axis clockwise from north. None when a corner has no pixel.
    """
    length, width, height = size
    a = np.radians(yaw_deg)
    fwd, right = np.array([np.sin(a), np.cos(a)]), np.array([np.cos(a), -np.sin(a)])
    corners = [
        np.r_[sx * length / 2 * fwd + sy * width / 2 * right, z]
        for sx in (-1, 1)
        for sy in (-1, 1)
        for z in (0.0, height)
    ]
    lat, lon, h = enu_to_geodetic(np.array(corners), LocalOrigin(*centre))
    px, ok = world_to_pixel(cam, intrinsics, lat, lon, h)
    if not ok.all():
        return None
    (x1, y1), (x2, y2) = px.min(axis=0) + 0.5, px.max(axis=0) + 0.5
    return BBox(x1=float(x1), y1=float(y1), x2=float(x2), y2=float(y2))
