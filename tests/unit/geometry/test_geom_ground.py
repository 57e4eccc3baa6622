"""Ray to ground: 1 cm round trips (flat and DEM), refused rays, DEM convergence and occlusion."""

from __future__ import annotations

import numpy as np
import pytest

from shared.geometry.camera import Distortion, Intrinsics
from shared.geometry.geodesy import LocalOrigin, ecef_to_geodetic, geodetic_to_ecef, geodetic_to_ned, ned_to_geodetic
from shared.geometry.ground import FixReason, pixels_to_ground
from shared.geometry.projection import CameraPose, world_to_pixel
from shared.geometry.rotation import Attitude
from shared.geometry.surface import EllipsoidHeight, HeightGrid, HomeAltitude

INTR = Intrinsics.from_hfov(1920, 1080, 62.0, Distortion(k1=-0.21, k2=0.06, k3=-0.008, p1=0.0009, p2=-0.0006))
LAT0, LON0 = 59.91, 10.75


def _visible_ground_points(pose: CameraPose, h_ground: float, seed: int, n: int = 20000):
    """Random ground points around the camera (near and far, log-uniform radius) that project onto the sensor."""
    rng = np.random.default_rng(seed)
    radius = np.exp(rng.uniform(np.log(0.5), np.log(4000.0), n))
    az = rng.uniform(0, 2 * np.pi, n)
    ned = np.column_stack([radius * np.cos(az), radius * np.sin(az), np.zeros(n)])
    lat, lon, _ = ned_to_geodetic(ned, LocalOrigin(pose.lat, pose.lon, h_ground))
    h = np.full(n, h_ground)
    uv, valid = world_to_pixel(pose, INTR, lat, lon, h)
    keep = valid & INTR.in_image(uv)
    return lat[keep], lon[keep], h[keep], uv[keep]


@pytest.mark.parametrize("gimbal_pitch", [-90.0, -70.0, -45.0, -25.0, -10.0])
@pytest.mark.parametrize(("altitude", "frame"), [(60.0, "heading"), (150.0, "platform"), (100.0, "earth")])
def test_round_trip_within_1cm(gimbal_pitch: float, altitude: float, frame: str) -> None:
    h_ground = 35.0
    platform = Attitude(47.0, 4.0, -7.0)
    gimbal_pitch_rel = gimbal_pitch - (platform.pitch_deg if frame == "platform" else 0.0)
    gimbal = Attitude(-20.0, gimbal_pitch_rel, 1.5)
    pose = CameraPose.from_platform(LAT0, LON0, h_ground + altitude, platform, gimbal, frame, [0.1, 0.05, 0.2])  # type: ignore[arg-type]
    lat, lon, h, uv = _visible_ground_points(pose, h_ground, seed=int(altitude - gimbal_pitch))
    assert lat.size > 30
    for surface in (EllipsoidHeight(h_ground), HomeAltitude(h_ground - 5.0, 5.0)):
        fix = pixels_to_ground(pose, INTR, uv, surface)
        assert fix.valid.all(), fix.reason_names()
        err = np.linalg.norm(geodetic_to_ecef(fix.lat, fix.lon, fix.h) - geodetic_to_ecef(lat, lon, h), axis=1)
        assert err.max() < 0.01


def test_horizon_and_behind_rays_are_refused() -> None:
    pose = CameraPose.from_platform(LAT0, LON0, 100.0, Attitude(0, 0, 0), Attitude(0, 0, 0), "earth")
    pinhole = Intrinsics.from_hfov(1920, 1080, 62.0)
    f = pinhole.fy

    def pixel_at_depression(deg: float) -> list[float]:
        return [pinhole.cx, pinhole.cy + f * np.tan(np.radians(deg))]

    # Horizon dip at 100 m is about 0.32 deg; 5 deg up points away; 1 deg down hits ~5.7 km away.
    px = [pixel_at_depression(-5.0), pixel_at_depression(0.1), pixel_at_depression(1.0), [np.nan, 10.0]]
    fix = pixels_to_ground(pose, pinhole, px, EllipsoidHeight(0.0))
    assert list(fix.reason) == [FixReason.BEHIND_CAMERA, FixReason.ABOVE_HORIZON, FixReason.OK, FixReason.NO_RAY]
    assert np.isnan(fix.lat[[0, 1, 3]]).all()
    assert 5000.0 < fix.range_m[2] < 6500.0
    short = pixels_to_ground(pose, pinhole, px[2:3], EllipsoidHeight(0.0), max_range_m=2000.0)
    assert short.reason[0] == FixReason.BEYOND_MAX_RANGE
    below = pixels_to_ground(pose, pinhole, px, EllipsoidHeight(150.0))
    assert (below.reason[:3] == FixReason.CAMERA_BELOW_SURFACE).all()


def _hilly_grid() -> HeightGrid:
    origin = LocalOrigin(LAT0, LON0, 0.0)
    dlat, dlon = 1e-4, 2e-4  # ~11 m x 11 m
    rows, cols = 260, 260
    lat0, lon0 = LAT0 - rows / 2 * dlat, LON0 - cols / 2 * dlon
    la, lo = np.meshgrid(lat0 + np.arange(rows) * dlat, lon0 + np.arange(cols) * dlon, indexing="ij")
    ned = geodetic_to_ned(la.ravel(), lo.ravel(), np.zeros(la.size), origin)
    x, y = ned[:, 1], ned[:, 0]
    h = 60.0 + 0.04 * x + 18.0 * np.sin(2 * np.pi * x / 420.0) * np.cos(2 * np.pi * y / 330.0)
    return HeightGrid(h.reshape(rows, cols), lat0, lon0, dlat, dlon)


def _occluded(pose: CameraPose, grid: HeightGrid, lat, lon, h) -> np.ndarray:
    """Brute force: does the straight segment camera -> point dip under the terrain before the end?"""
    c = pose.ecef()
    p = geodetic_to_ecef(lat, lon, h)
    t = np.linspace(0.0, 0.995, 800)
    out = np.zeros(lat.size, dtype=bool)
    for i in range(lat.size):
        pts = c + t[:, None] * (p[i] - c)
        la, lo, hh = ecef_to_geodetic(pts)
        out[i] = np.any(hh < grid.height_at(la, lo) - 1e-3)
    return out


def test_dem_round_trip_converges_within_1cm_and_respects_occlusion() -> None:
    grid = _hilly_grid()
    pose = CameraPose.from_platform(
        LAT0, LON0, 230.0, Attitude(80.0, 3.0, -5.0), Attitude(-10.0, -38.0, 0.0), "heading"
    )
    rng = np.random.default_rng(3)
    ned = np.column_stack([rng.uniform(-1200, 1200, 30000), rng.uniform(-1200, 1200, 30000), np.zeros(30000)])
    lat, lon, _ = ned_to_geodetic(ned, LocalOrigin(LAT0, LON0, 0.0))
    h = grid.height_at(lat, lon)
    uv, valid = world_to_pixel(pose, INTR, lat, lon, h)
    keep = np.flatnonzero(valid & INTR.in_image(uv) & np.isfinite(h))[:300]
    lat, lon, h, uv = lat[keep], lon[keep], h[keep], uv[keep]
    assert lat.size == 300
    fix = pixels_to_ground(pose, INTR, uv, grid)
    assert fix.valid.all(), set(fix.reason_names())
    err = np.linalg.norm(geodetic_to_ecef(fix.lat, fix.lon, fix.h) - geodetic_to_ecef(lat, lon, h), axis=1)
    hidden = _occluded(pose, grid, lat, lon, h)
    assert (~hidden).sum() > 0.5 * lat.size
    assert err[~hidden].max() < 0.01


def test_dem_first_hit_is_the_ridge_that_hides_the_target() -> None:
    origin = LocalOrigin(LAT0, LON0, 0.0)
    dlat, dlon = 5e-5, 1e-4
    la, lo = np.meshgrid(
        LAT0 - 10 * dlat + np.arange(220) * dlat, LON0 - 50 * dlon + np.arange(100) * dlon, indexing="ij"
    )
    north = geodetic_to_ned(la.ravel(), lo.ravel(), np.zeros(la.size), origin)[:, 0]
    h = 60.0 * np.exp(-(((north - 300.0) / 40.0) ** 2))
    grid = HeightGrid(h.reshape(la.shape), LAT0 - 10 * dlat, LON0 - 50 * dlon, dlat, dlon)
    pose = CameraPose.from_platform(LAT0, LON0, 80.0, Attitude(0, 0, 0), Attitude(0, -8.0, 0), "earth")
    lat_t, lon_t, _ = ned_to_geodetic([[600.0, 0.0, 0.0]], origin)
    h_t = grid.height_at(lat_t, lon_t)
    assert _occluded(pose, grid, lat_t, lon_t, h_t)[0]
    uv, valid = world_to_pixel(pose, INTR, lat_t, lon_t, h_t)
    assert valid[0] and INTR.in_image(uv)[0]
    fix = pixels_to_ground(pose, INTR, uv, grid)
    assert fix.valid[0]
    hit_north = geodetic_to_ned(fix.lat, fix.lon, fix.h, origin)[0, 0]
    assert 200.0 < hit_north < 300.0  # on the ridge's near face
    assert abs(fix.h[0] - grid.height_at(fix.lat, fix.lon)[0]) < 1e-3


def test_dem_steep_slope_facing_an_oblique_camera() -> None:
    # A 40 deg slope rising towards the camera seen 20 deg below the horizon: h = h_ground + z(x) diverges
    # under plain fixed-point iteration (slope > depression); the bracketed search converges.
    origin = LocalOrigin(LAT0, LON0, 0.0)
    dlat, dlon = 5e-5, 1e-4
    la, lo = np.meshgrid(LAT0 + np.arange(200) * dlat, LON0 - 50 * dlon + np.arange(100) * dlon, indexing="ij")
    north = geodetic_to_ned(la.ravel(), lo.ravel(), np.zeros(la.size), origin)[:, 0]
    h = np.clip((north - 300.0) * np.tan(np.radians(40.0)), 0.0, 200.0)
    grid = HeightGrid(h.reshape(la.shape), LAT0, LON0 - 50 * dlon, dlat, dlon)
    pose = CameraPose.from_platform(LAT0, LON0, 150.0, Attitude(0, 0, 0), Attitude(0, -20.0, 0), "earth")
    lat_t, lon_t, _ = ned_to_geodetic([[420.0, 3.0, 0.0], [380.0, -8.0, 0.0]], origin)
    h_t = grid.height_at(lat_t, lon_t)
    uv, valid = world_to_pixel(pose, INTR, lat_t, lon_t, h_t)
    assert valid.all() and INTR.in_image(uv).all()
    fix = pixels_to_ground(pose, INTR, uv, grid)
    err = np.linalg.norm(geodetic_to_ecef(fix.lat, fix.lon, fix.h) - geodetic_to_ecef(lat_t, lon_t, h_t), axis=1)
    assert fix.valid.all() and err.max() < 0.01


def test_dem_refusals_and_file_layout(tmp_path) -> None:
    grid = _hilly_grid()
    path = tmp_path / "dem.npz"
    grid.save_npz(path)
    loaded = HeightGrid.load_npz(path)
    assert np.array_equal(loaded.heights, grid.heights) and loaded.dlat == grid.dlat
    gt = (grid.lon0 - grid.dlon / 2, grid.dlon, 0.0, grid.lat0 - grid.dlat / 2, 0.0, grid.dlat)
    from_gt = HeightGrid.from_gdal_geotransform(grid.heights, gt)
    assert np.allclose(
        [from_gt.lat0, from_gt.lon0, from_gt.dlat, from_gt.dlon], [grid.lat0, grid.lon0, grid.dlat, grid.dlon]
    )
    assert np.isclose(from_gt.height_at(LAT0, LON0)[0], grid.height_at(LAT0, LON0)[0])
    look_far = CameraPose.from_platform(LAT0, LON0, 300.0, Attitude(0, 0, 0), Attitude(0, -3.0, 0), "earth")
    fix = pixels_to_ground(look_far, INTR, [[INTR.cx, INTR.cy]], grid)
    assert fix.reason[0] == FixReason.OUTSIDE_DEM
    low = CameraPose.from_platform(LAT0, LON0, 20.0, Attitude(0, 0, 0), Attitude(0, -60.0, 0), "earth")
    assert pixels_to_ground(low, INTR, [[INTR.cx, INTR.cy]], grid).reason[0] == FixReason.CAMERA_BELOW_SURFACE
    np.savez(tmp_path / "msl.npz", heights=grid.heights, lat0=1.0, lon0=1.0, dlat=1.0, dlon=1.0, height_reference="msl")
    with pytest.raises(ValueError):
        HeightGrid.load_npz(tmp_path / "msl.npz")
