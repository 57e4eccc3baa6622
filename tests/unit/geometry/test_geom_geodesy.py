"""Geodesy: ECEF, local frames, UTM zones (edges, Norway/Svalbard), grid convergence."""

from __future__ import annotations

import numpy as np
import pyproj
import pytest

from shared.geometry.geodesy import (
    WGS84_A,
    WGS84_B,
    LocalOrigin,
    UtmZone,
    ecef_to_geodetic,
    from_utm,
    geodetic_to_ecef,
    geodetic_to_enu,
    geodetic_to_ned,
    grid_convergence_deg,
    grid_to_true_azimuth,
    ned_to_geodetic,
    to_utm,
    utm_zone,
    utm_zone_numbers,
)


def test_ecef_known_points_and_round_trip() -> None:
    xyz = geodetic_to_ecef([0.0, 90.0], [0.0, 0.0], [0.0, 10.0])
    assert np.allclose(xyz[0], [WGS84_A, 0, 0], atol=1e-6)
    assert np.allclose(xyz[1], [0, 0, WGS84_B + 10.0], atol=1e-6)
    rng = np.random.default_rng(0)
    lat, lon, h = rng.uniform(-89, 89, 1000), rng.uniform(-180, 180, 1000), rng.uniform(-100, 9000, 1000)
    la, lo, hh = ecef_to_geodetic(geodetic_to_ecef(lat, lon, h))
    assert np.max(np.abs(la - lat)) < 1e-10 and np.max(np.abs(lo - lon)) < 1e-10
    assert np.max(np.abs(hh - h)) < 1e-6


def test_local_frames() -> None:
    origin = LocalOrigin(59.9, 10.7, 120.0)
    lat, lon, h = ned_to_geodetic([[100.0, -50.0, 20.0]], origin)
    assert np.allclose(geodetic_to_ned(lat, lon, h, origin), [[100.0, -50.0, 20.0]], atol=1e-7)
    assert np.allclose(geodetic_to_enu(lat, lon, h, origin), [[-50.0, 100.0, -20.0]], atol=1e-7)
    assert lat[0] > origin.lat and lon[0] < origin.lon and h[0] < origin.h  # north, west, lower


def test_zone_numbers_edges_and_exceptions() -> None:
    assert list(utm_zone_numbers([0, 0, 0, 0, 0], [11.999999, 12.0, -180.0, 179.9999, 180.0])) == [32, 33, 1, 60, 1]
    assert utm_zone(60.0, 5.0).number == 32  # Norway
    assert utm_zone(60.0, 5.0, exceptions=False).number == 31
    assert utm_zone(55.9, 5.0).number == 31
    assert utm_zone(78.0, 10.0).number == 33  # Svalbard: zone 32X does not exist
    assert utm_zone(78.0, 10.0, exceptions=False).number == 32
    assert [utm_zone(78.0, lon).number for lon in (5.0, 20.0, 25.0, 40.0)] == [31, 33, 35, 37]
    assert UtmZone(32, True).epsg == 32632 and UtmZone(33, False).epsg == 32733
    assert utm_zone(-33.9, 18.4) == UtmZone(34, False)
    with pytest.raises(ValueError):
        utm_zone(84.5, 0.0)


def test_points_straddling_a_zone_edge() -> None:
    lat = np.array([48.0, 48.0])
    lon = np.array([11.999, 12.001])  # 150 m apart across the 32/33 edge
    auto = to_utm(lat, lon)
    assert list(auto.zone_number) == [32, 33]
    zone = UtmZone(32, True)
    fixed = to_utm(lat, lon, zone=zone)
    dist_grid = np.hypot(np.diff(fixed.easting), np.diff(fixed.northing))[0]
    _, _, dist_true = pyproj.Geod(ellps="WGS84").inv(lon[0], lat[0], lon[1], lat[1])
    assert abs(dist_grid / dist_true - 1.0) < 1e-3  # scale factor at the zone edge only
    assert abs(auto.easting[1] - auto.easting[0]) > 400_000  # per-point zones are not comparable
    la, lo = from_utm(fixed.easting, fixed.northing, zone)
    assert np.allclose(la, lat, atol=1e-10) and np.allclose(lo, lon, atol=1e-10)
    for i in range(2):
        z = UtmZone(int(auto.zone_number[i]), bool(auto.north[i]))
        la, lo = from_utm(auto.easting[i], auto.northing[i], z)
        assert np.allclose([la[0], lo[0]], [lat[i], lon[i]], atol=1e-10)


@pytest.mark.parametrize(("lat", "lon"), [(60.0, 12.0), (60.0, 7.0), (-35.0, 20.0), (10.0, 9.0)])
def test_grid_convergence_sign_by_finite_difference(lat: float, lon: float) -> None:
    zone = utm_zone(lat, lon)
    utm = to_utm([lat - 1e-5, lat + 1e-5], [lon, lon], zone=zone)
    grid_az_of_true_north = np.degrees(np.arctan2(np.diff(utm.easting), np.diff(utm.northing)))[0]
    gamma = grid_convergence_deg(lat, lon, zone)[0]
    assert abs(gamma + grid_az_of_true_north) < 1e-6
    true_az = grid_to_true_azimuth(grid_az_of_true_north, lat, lon, zone)[0]
    assert abs((true_az + 180.0) % 360.0 - 180.0) < 1e-6
