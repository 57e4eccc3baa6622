"""Rendering: reproducible frames, boxes that contain footprint and pixels, 1 cm cast-back, thermal contrast."""

from __future__ import annotations

import numpy as np
import pytest

from services.sim.world.render import RenderOptions
from services.sim.world.scene import World
from services.sim.world.simcam import Frame, SimulatedCamera
from shared.geometry.geodesy import geodetic_to_ecef
from shared.geometry.ground import pixels_to_ground
from shared.geometry.projection import world_to_pixel

TIMES = (6.0, 31.5)
TOL_PX = 0.01


def _footprint_geodetic(world: World, frame: Frame, actor_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The actor's footprint outline as WGS84 points, built from its state independently of the renderer."""
    st = next(s for s in world.state_at(frame.t).actors if s.id == actor_id)
    fp = world.body(actor_id).footprint(64)
    if len(fp) == 4:
        fp = np.vstack([fp[i] + (fp[(i + 1) % 4] - fp[i]) * f for i in range(4) for f in np.linspace(0, 1, 16)])
    c, s = np.cos(st.yaw_map_rad), np.sin(st.yaw_map_rad)
    x = st.x + c * fp[:, 0] - s * fp[:, 1]
    y = st.y + s * fp[:, 0] + c * fp[:, 1]
    lat, lon = world.frame.to_geodetic(x, y)
    return lat, lon, np.full(len(x), st.h)


@pytest.fixture(scope="module")
def frames(uav_cam: SimulatedCamera, mast_cam: SimulatedCamera) -> list[tuple[SimulatedCamera, Frame]]:
    return [(cam, cam.frame(i, t)) for cam in (uav_cam, mast_cam) for i, t in enumerate(TIMES)]


def test_same_seed_same_frame(small_world: World, uav_cam: SimulatedCamera) -> None:
    a = uav_cam.frame(2, 9.0)
    fresh = SimulatedCamera(small_world, uav_cam.cam, 11, RenderOptions(sensor_noise=False))
    b = fresh.frame(2, 9.0)
    assert np.array_equal(a.result.image, b.result.image)
    assert a.result.truths == b.result.truths
    c = uav_cam.frame(2, 9.5)
    assert not np.array_equal(a.result.image, c.result.image)


def test_frames_have_objects(frames: list[tuple[SimulatedCamera, Frame]]) -> None:
    for cam, f in frames:
        spec = cam.cam.spec
        shape = (spec.height, spec.width) + ((3,) if spec.modality == "rgb" else ())
        assert f.result.image.shape == shape and f.result.image.dtype == np.uint8
    assert sum(len(f.result.truths) for _, f in frames) > 10


def test_box_contains_projected_footprint_and_rendered_pixels(
    small_world: World, frames: list[tuple[SimulatedCamera, Frame]]
) -> None:
    checked = 0
    for _, f in frames:
        k = f.view.intrinsics
        for o in f.result.truths:
            x1, y1, x2, y2 = o.bbox
            lat, lon, h = _footprint_geodetic(small_world, f, o.actor_id)
            px, ok = world_to_pixel(f.view.pose, k, lat, lon, h)
            on = ok & k.in_image(px)
            edge = px[on] + 0.5
            assert (edge[:, 0] >= x1 - TOL_PX).all() and (edge[:, 0] <= x2 + TOL_PX).all()
            assert (edge[:, 1] >= y1 - TOL_PX).all() and (edge[:, 1] <= y2 + TOL_PX).all()
            rows, cols = np.nonzero(f.result.ids == o.actor_id)
            assert len(rows) == o.visible_px
            if len(rows):
                assert cols.min() + 0.5 >= x1 - 1.0 and cols.max() + 0.5 <= x2 + 1.0
                assert rows.min() + 0.5 >= y1 - 1.0 and rows.max() + 0.5 <= y2 + 1.0
            assert 0.0 <= o.occlusion <= 1.0 and 0.0 <= o.truncation <= 1.0
            checked += 1
    assert checked > 10


def test_ground_pixel_casts_back_within_a_centimetre(
    small_world: World, frames: list[tuple[SimulatedCamera, Frame]]
) -> None:
    errors = []
    for _, f in frames:
        assert not f.view.intrinsics.distortion.is_zero
        for o in f.result.truths:
            if not o.pixel_in_image:
                continue
            fix = pixels_to_ground(f.view.pose, f.view.intrinsics, np.array([o.pixel]), small_world.ground)
            assert fix.valid[0]
            back = geodetic_to_ecef(fix.lat, fix.lon, fix.h)[0]
            truth = geodetic_to_ecef(o.lat, o.lon, o.h)[0]
            errors.append(float(np.linalg.norm(back - truth)))
    assert len(errors) > 10
    assert max(errors) < 0.01


def test_zoomed_view_casts_back_too(small_world: World, uav_cam: SimulatedCamera) -> None:
    cam = SimulatedCamera(
        small_world, uav_cam.cam.model_copy(update={"zoom": 3.0}), 11, RenderOptions(sensor_noise=False)
    )
    st = small_world.state_at(20.0)
    person = next(s for s in st.actors if s.kind == "person")
    cam.rig.point_at(person.lat, person.lon, person.h)
    f = cam.frame(0, 20.0)
    hit = [o for o in f.result.truths if o.actor_id == person.id]
    assert hit and hit[0].pixel_in_image
    k = f.view.intrinsics
    assert abs(hit[0].pixel[0] - k.cx) < 1.0 and abs(hit[0].pixel[1] - k.cy) < 1.0
    fix = pixels_to_ground(f.view.pose, k, np.array([hit[0].pixel]), small_world.ground)
    err = geodetic_to_ecef(fix.lat, fix.lon, fix.h)[0] - geodetic_to_ecef(person.lat, person.lon, person.h)[0]
    assert float(np.linalg.norm(err)) < 0.01


def test_thermal_people_hotter_than_their_surroundings(mast_cam: SimulatedCamera) -> None:
    compared = 0
    for i, t in enumerate(np.arange(0.0, 120.0, 7.5)):
        f = mast_cam.frame(i, float(t))
        img = f.result.image.astype(np.float32)
        ids = f.result.ids
        for o in f.result.truths:
            if o.kind != "person" or o.visible_px < 25:
                continue
            x1, y1, x2, y2 = (int(v) for v in o.bbox)
            pad = max(4, (x2 - x1))
            ring = np.zeros_like(ids, dtype=bool)
            ring[max(0, y1 - pad) : y2 + pad, max(0, x1 - pad) : x2 + pad] = True
            ring[y1:y2, x1:x2] = False
            ring &= ids == 0
            person = img[ids == o.actor_id].mean()
            assert person > img[ring].mean() + 15.0
            compared += 1
        if compared >= 3:
            break
    assert compared >= 1


def test_night_rgb_is_darker(small_world: World, uav_cam: SimulatedCamera) -> None:
    night = SimulatedCamera(small_world, uav_cam.cam, 11, RenderOptions(night=True))
    day = uav_cam.frame(0, 10.0).result.image
    dark = night.frame(0, 10.0).result.image
    assert dark.mean() < 0.3 * day.mean()
    assert dark.std() > 1.0
