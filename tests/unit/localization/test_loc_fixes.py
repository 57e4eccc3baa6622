"""Fix building through the service: noiseless round trips, anchors, ids, refusals and dead letters."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyproj
import pytest

from services.localization.config import AnchorPoint, AnchorSettings, EllipsoidGround, GridGround, HomeGround
from services.localization.service import SERVICE, LocalizationService
from shared.contracts import topics
from shared.contracts.base import Message
from shared.contracts.common import AltitudeReference, GeoPosition, ObjectClass
from shared.contracts.deadletter import DeadLetter
from shared.contracts.frames import PoseQuality
from shared.contracts.localization import FixSource, LocalizedObject
from shared.contracts.tracks import TrackerKind, TrackState, TrackUpdate
from shared.geometry.geodesy import LocalOrigin, enu_to_geodetic
from shared.geometry.projection import world_to_pixel
from shared.geometry.surface import HeightGrid
from tests.unit.localization import loc_builders as b

Outbox = list[tuple[str, Message]]


def make_service(tmp_path: Path, **kwargs: object) -> tuple[LocalizationService, Outbox]:
    b.write_calibration(tmp_path)
    out: Outbox = []
    # the builders' frames are captured from T0 on: the staleness budget is measured from there
    service = LocalizationService(
        b.settings(tmp_path, **kwargs), lambda topic, m: out.append((topic, m)), wall=b.T0.timestamp
    )
    return service, out


@pytest.mark.parametrize("pitch", [-90.0, -60.0, -45.0, -25.0, -10.0])
def test_noiseless_fixes_land_within_1_cm_with_distortion(tmp_path: Path, pitch: float) -> None:
    service, out = make_service(tmp_path)
    p = b.pose(gimbal=(10.0, pitch, 0.0))
    truth, pixels = b.visible_ground_points(p, 80)
    assert len(truth) > 30
    message = b.detections(b.frame_ref(p), [b.box_at(tuple(px)) for px in pixels])
    objects = service.handle(topics.detections("uav1", "rgb"), message)
    assert len(objects) == len(truth)
    assert b.distances_m(objects, truth).max() < 0.01
    assert [t for t, _ in out] == [topics.localized("uav1", "rgb")] * len(objects)


def test_utm_matches_an_independent_projection(tmp_path: Path) -> None:
    service, _ = make_service(tmp_path)
    p = b.pose()
    _, pixels = b.visible_ground_points(p, 10)
    objects = service.handle("t", b.detections(b.frame_ref(p), [b.box_at(tuple(px)) for px in pixels]))
    to_34n = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32634", always_xy=True)
    for obj in objects:
        e, n = to_34n.transform(obj.position.lon, obj.position.lat)
        assert (obj.utm.zone, obj.utm.hemisphere, obj.utm.epsg) == (34, "N", 32634)
        assert abs(obj.utm.easting - e) < 1e-6 and abs(obj.utm.northing - n) < 1e-6
        assert obj.position.alt_ref is AltitudeReference.ELLIPSOID
        assert abs(obj.position.alt_m - b.GROUND_H) < 1e-4


def test_bottom_anchor_takes_the_middle_of_the_bottom_edge(tmp_path: Path) -> None:
    anchors = {ObjectClass.PERSON: AnchorSettings(point=AnchorPoint.BOTTOM)}
    service, _ = make_service(tmp_path, anchors=anchors)
    p = b.pose()
    truth, pixels = b.visible_ground_points(p, 30)
    boxes = [b.box_at(tuple(px), bottom=True) for px in pixels]
    objects = service.handle("t", b.detections(b.frame_ref(p), boxes, label=ObjectClass.PERSON))
    assert b.distances_m(objects, truth).max() < 0.01
    centroids = service.handle("t", b.detections(b.frame_ref(p), boxes, label=ObjectClass.UNKNOWN))
    assert b.distances_m(centroids, truth).min() > 0.5  # the same boxes' centres are elsewhere


def test_height_grid_round_trip(tmp_path: Path) -> None:
    """Terrain with a 20 m hill: the fixes follow the grid, not a flat ground."""
    lat0, lon0, d = b.LAT - 0.01, b.LON - 0.012, 1e-4
    rows, cols = 200, 240
    la, lo = np.meshgrid(lat0 + d * np.arange(rows), lon0 + d * np.arange(cols), indexing="ij")
    heights = b.GROUND_H + 20.0 * np.exp(-(((la - b.LAT) / 0.003) ** 2 + ((lo - b.LON - 0.002) / 0.004) ** 2))
    grid = HeightGrid(heights, lat0, lon0, d, d)
    grid.save_npz(tmp_path / "dem.npz")
    service, _ = make_service(tmp_path, ground=GridGround(kind="grid", path=tmp_path / "dem.npz"))
    p = b.pose(gimbal=(10.0, -40.0, 0.0))
    flat, _ = b.visible_ground_points(p, 60)
    truth = np.column_stack([flat[:, :2], grid.height_at(flat[:, 0], flat[:, 1])])
    px, ok = world_to_pixel(b.camera_pose(p), b.LENS, truth[:, 0], truth[:, 1], truth[:, 2])
    keep = ok & b.LENS.in_image(px)
    objects = service.handle("t", b.detections(b.frame_ref(p), [b.box_at(tuple(q)) for q in px[keep]]))
    assert len(objects) == keep.sum() > 20
    assert np.ptp(truth[keep, 2]) > 3.0 and truth[keep, 2].min() > b.GROUND_H + 10.0  # on the hill
    assert b.distances_m(objects, truth[keep]).max() < 0.01


@pytest.mark.parametrize(("pitch", "tolerance_m"), [(-90.0, 0.02), (-45.0, 0.02), (-20.0, 0.02)])
def test_contact_point_is_the_footprint_centre_of_upright_objects(
    tmp_path: Path, pitch: float, tolerance_m: float
) -> None:
    """Cuboids 0.4 x 0.5 x 1.75 m at random turns: their boxes' contact points land on their footprint centres."""
    height = 1.75
    contact = {ObjectClass.PERSON: AnchorSettings(point=AnchorPoint.CONTACT, height_m=height)}
    service, _ = make_service(tmp_path, anchors=contact)
    p = b.pose(gimbal=(10.0, pitch, 0.0))
    cam = b.camera_pose(p)
    points, _ = b.visible_ground_points(p, 40, seed=3)
    rng = np.random.default_rng(1)
    found = [(q, b.object_box(cam, b.LENS, tuple(q), (0.4, 0.5, height), float(rng.uniform(0, 360)))) for q in points]
    kept = [(q, box) for q, box in found if box is not None and box.inside(b.WIDTH, b.HEIGHT)]
    truth = np.array([q for q, _ in kept])
    boxes = [box for _, box in kept]
    frame = b.frame_ref(p)
    at_contact = service.handle("t", b.detections(frame, boxes, label=ObjectClass.PERSON))
    at_centroid = service.handle("t", b.detections(frame, boxes, label=ObjectClass.UNKNOWN))
    assert len(at_contact) == len(truth) > 15
    assert b.distances_m(at_contact, truth).max() < tolerance_m
    if pitch > -80.0:  # seen obliquely the box centre is well off the ground contact
        assert np.median(b.distances_m(at_centroid, truth)) > 0.4


def test_ids_are_stable_per_input_and_index(tmp_path: Path) -> None:
    service, _ = make_service(tmp_path)
    p = b.pose()
    _, pixels = b.visible_ground_points(p, 3)
    boxes = [b.box_at(tuple(px)) for px in pixels[:3]]
    message = b.detections(b.frame_ref(p), boxes, track_ids=[None, "t7", None], message_id="det-42")
    first = service.handle("t", message)
    again = service.handle("t", message)
    assert [o.id for o in first] == [o.id for o in again]
    assert len({o.id for o in first}) == 3
    assert [o.object_id for o in first] == ["det-42:0", "t7", "det-42:2"]
    assert [o.tracked for o in first] == [False, True, False]
    assert all(o.source is FixSource.DETECTION for o in first)
    other = service.handle("t", b.detections(b.frame_ref(p), boxes, message_id="det-43"))
    assert not {o.id for o in other} & {o.id for o in first}


def test_rays_above_the_horizon_are_refused_and_counted(tmp_path: Path) -> None:
    """A level camera: its middle row looks at the horizon (the ray clears the curved earth), the rows above
    it look up (the ray's line meets the ground only behind the camera), the rows below see the ground."""
    service, out = make_service(tmp_path)
    p = b.pose(gimbal=(10.0, 0.0, 0.0))
    cx, cy = b.LENS.cx, b.LENS.cy
    boxes = [b.box_at((cx, cy)), b.box_at((cx, 40.0)), b.box_at((cx, cy + 150.0))]
    objects = service.handle("t", b.detections(b.frame_ref(p), boxes, message_id="m1"))
    assert [o.object_id for o in objects] == ["m1:2"]
    stats = service.stats()
    assert stats["refused_above_horizon"] == 1 and stats["refused_behind_camera"] == 1
    assert [t for t, _ in out] == [topics.localized("uav1", "rgb")]  # refusals are not dead letters


@pytest.mark.parametrize("quality", [PoseQuality.MISSING, PoseQuality.STALE])
def test_frames_without_a_usable_pose_give_nothing_and_no_dead_letter(tmp_path: Path, quality: PoseQuality) -> None:
    service, out = make_service(tmp_path)
    p = b.pose()
    message = b.detections(b.frame_ref(p, quality=quality), [b.box_at((640.0, 500.0))])
    assert service.handle("t", message) == []
    no_pose = b.detections(b.frame_ref(None), [b.box_at((640.0, 500.0))])
    assert service.handle("t", no_pose) == []
    assert out == []
    assert service.stats()["no_pose"] == 2


def test_unknown_interior_orientation_is_dead_lettered(tmp_path: Path) -> None:
    service, out = make_service(tmp_path)
    message = b.detections(b.frame_ref(b.pose(), calibration=None), [b.box_at((640.0, 500.0))])
    assert service.handle(topics.detections("uav1", "rgb"), message) == []
    [(topic, letter)] = out
    assert topic == topics.dead_letter(SERVICE)
    assert isinstance(letter, DeadLetter)
    assert "no interior orientation for uav1/rgb" in letter.reason
    assert letter.topic == topics.detections("uav1", "rgb")
    assert service.stats()["dead_lettered"] == 1


def test_altitudes_above_msl_need_the_geoid_and_home_relative_ones_need_home(tmp_path: Path) -> None:
    base = b.pose()
    truth, pixels = b.visible_ground_points(base, 5)
    box = b.box_at(tuple(pixels[0]))
    h = base.position.alt_m

    def with_altitude(alt: float, ref: AltitudeReference) -> object:
        position = GeoPosition(lat=base.position.lat, lon=base.position.lon, alt_m=alt, alt_ref=ref)
        return b.detections(b.frame_ref(base.model_copy(update={"position": position})), [box])

    msl, home = with_altitude(h - 35.0, AltitudeReference.MSL), with_altitude(h - 250.0, AltitudeReference.HOME)
    refusing, out = make_service(tmp_path)
    assert refusing.handle("t", msl) == [] and refusing.handle("t", home) == []  # type: ignore[arg-type]
    reasons = [m.reason for _, m in out if isinstance(m, DeadLetter)]
    assert "geoid_undulation_m" in reasons[0] and "home height" in reasons[1]
    knowing, _ = make_service(tmp_path, geoid_undulation_m=35.0, homes={"uav1": 250.0})
    for message in (msl, home):
        [obj] = knowing.handle("t", message)  # type: ignore[arg-type]
        assert b.distances_m([obj], truth[:1])[0] < 0.01


def test_home_ground_and_missing_ground(tmp_path: Path) -> None:
    p = b.pose()
    truth, pixels = b.visible_ground_points(p, 5)
    message = b.detections(b.frame_ref(p), [b.box_at(tuple(pixels[0]))])
    home, _ = make_service(tmp_path, ground=HomeGround(kind="home", offset_m=-10.0), homes={"uav1": b.GROUND_H + 10})
    assert b.distances_m(home.handle("t", message), truth[:1])[0] < 0.01
    nothing, out = make_service(tmp_path, ground=None)
    assert nothing.handle("t", message) == []
    assert "no ground surface configured for uav1/rgb" in out[0][1].reason  # type: ignore[attr-defined]


def test_uncertainty_is_stated_and_grows_with_an_extrapolated_pose(tmp_path: Path) -> None:
    service, _ = make_service(tmp_path, ground=EllipsoidGround(kind="ellipsoid", height_m=b.GROUND_H, sigma_m=0.5))
    p = b.pose(velocity=(8.0, 3.0, 0.0))
    _, pixels = b.visible_ground_points(p, 5)
    box = [b.box_at(tuple(pixels[0]))]
    [fresh] = service.handle("t", b.detections(b.frame_ref(p), box))
    old = b.frame_ref(p, quality=PoseQuality.EXTRAPOLATED).model_copy(update={"pose_age_s": 0.5})
    [stale] = service.handle("t", b.detections(old, box))
    u = fresh.uncertainty
    assert 1.6448 * u.ellipse_major_m <= u.ce90_m <= 2.1461 * u.ellipse_major_m  # CE90 of a 1-sigma ellipse
    assert 0.0 < u.ellipse_minor_m <= u.ellipse_major_m and 0.0 <= u.ellipse_azimuth_deg < 180.0
    assert u.le90_m > 0.0
    assert stale.uncertainty.ce90_m > u.ce90_m + 1.0  # 0.5 s at 8.5 m/s


def test_track_updates_are_localized_by_track_id(tmp_path: Path) -> None:
    service, _ = make_service(tmp_path)
    p = b.pose()
    _, pixels = b.visible_ground_points(p, 3)

    def update(state: TrackState, box: bool = True) -> TrackUpdate:
        return TrackUpdate(
            track_id="s3",
            frame=b.frame_ref(p),
            tracker=TrackerKind.CSRT,
            label=ObjectClass.VEHICLE,
            state=state,
            box=b.box_at(tuple(pixels[0])) if box else None,
            confidence=None,
        )

    [obj] = service.handle("t", update(TrackState.TRACKING))
    assert isinstance(obj, LocalizedObject)
    assert (obj.source, obj.object_id, obj.label, obj.score) == (FixSource.TRACK, "s3", ObjectClass.VEHICLE, 1.0)
    assert obj.tracked
    assert len(service.motion) == 1
    assert service.handle("t", update(TrackState.LOST, box=False)) == []
    assert service.handle("t", update(TrackState.STOPPED, box=False)) == []
    assert len(service.motion) == 0


def test_a_moving_tracked_object_gets_speed_and_heading(tmp_path: Path) -> None:
    """A vehicle driving 12 m/s to the north-east, seen at 10 frames/s; noiseless boxes."""
    service, _ = make_service(tmp_path)
    p = b.pose(gimbal=(45.0, -45.0, 0.0))
    cam = b.camera_pose(p)
    start, _ = b.visible_ground_points(p, 1, seed=5)
    speeds, headings = [], []
    for k in range(40):
        t = k / 10.0
        enu = np.array([[12.0 * t * np.sin(np.radians(45.0)), 12.0 * t * np.cos(np.radians(45.0)), 0.0]])
        lat, lon, _ = enu_to_geodetic(enu, LocalOrigin(*start[0]))
        px, _ = world_to_pixel(cam, b.LENS, lat, lon, [b.GROUND_H])
        message = b.detections(b.frame_ref(p, seq=k, t=t), [b.box_at(tuple(px[0]))], track_ids=["v1"])
        [obj] = service.handle("t", message)
        speeds.append(obj.speed_mps)
        headings.append(obj.heading_deg)
    assert speeds[0] is None and headings[0] is None  # not converged after one fix
    assert abs(speeds[-1] - 12.0) < 0.2  # type: ignore[operator]
    assert abs(headings[-1] - 45.0) < 1.0  # type: ignore[operator]
