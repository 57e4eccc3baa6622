"""The demo's base layers: the world orthophoto and the harbour chart lie where the simulated scenes are."""

from __future__ import annotations

from pathlib import Path

import cv2
import morecantile
import numpy as np
import pytest
from pyproj import Transformer

from services.backend.basemaps.geotiff import GeoTiff
from services.sim.basemap import LAND_RGB, PIER_RGB, WATER_RGB, chart_colours, harbour_chart, world_orthophoto
from services.sim.harbour.coast import Coast
from services.sim.harbour.config import HarbourConfig
from services.sim.harbour.geo import EnuFrame
from services.sim.harbour.world import HarbourWorld
from services.sim.world.config import WorldConfig
from services.sim.world.scene import get_world
from services.sim.world.texture import ALBEDO_BGR, Material

TMS = morecantile.tms.get("WebMercatorQuad")
TO_MERCATOR = Transformer.from_crs("EPSG:4326", "EPSG:3857", always_xy=True)


def pixel_at(source: GeoTiff, lat: float, lon: float, z: int) -> np.ndarray:
    """The BGR(A) pixel of the served tile over (lat, lon)."""
    t = TMS.tile(lon, lat, z)
    tile = source.tile(t.z, t.x, t.y)
    assert tile is not None
    img = cv2.imdecode(np.frombuffer(tile.data, np.uint8), cv2.IMREAD_UNCHANGED)
    b = TMS.xy_bounds(t)
    x, y = TO_MERCATOR.transform(lon, lat)
    col = int((x - b.left) / (b.right - b.left) * 256)
    row = int((b.top - y) / (b.top - b.bottom) * 256)
    return img[row, col]


@pytest.mark.slow
def test_world_orthophoto_puts_roads_and_roofs_where_the_world_has_them(tmp_path: Path) -> None:
    world = get_world(WorldConfig(seed=7))
    source = GeoTiff(world_orthophoto(tmp_path, 7))
    assert source.info.max_zoom == 19 and source.info.name == "Simulated world orthophoto"
    asphalt = np.array(ALBEDO_BGR[Material.ASPHALT], float)
    road = world.layout.roads[0].centreline
    # points on the centreline a lane's width from the dashed centre marking
    points, dirs = road.at(np.linspace(5.0, road.length - 5.0, 12))
    normals = np.column_stack([-dirs[:, 1], dirs[:, 0]])
    lat, lon = world.frame.to_geodetic(*(points + 1.6 * normals).T)
    on_road = [
        np.abs(pixel_at(source, la, lo, 19)[:3].astype(float) - asphalt).max() for la, lo in zip(lat, lon, strict=True)
    ]
    assert np.median(on_road) < 30, on_road
    b = world.layout.buildings[0]
    roof = world.frame.to_geodetic(b.x, b.y)
    grass = world.frame.to_geodetic(b.x + b.length + 12.0, b.y + b.width + 12.0)
    assert np.abs(pixel_at(source, *roof, 19)[:3].astype(float) - b.roof_bgr).max() < 45
    assert np.abs(pixel_at(source, *grass, 19)[:3].astype(float) - asphalt).max() > 25
    source.close()


def test_chart_colours_follow_the_coast_model() -> None:
    coast = Coast(
        foot=(0.0, 100.0),
        angle=0.0,
        wiggle=((2.0, 150.0, 0.0),),
        quay_height=2.0,
        pier_u=0.0,
        pier_length=30.0,
        pier_width=6.0,
        buildings=((80.0, 20.0, 10.0, 8.0, 6.0),),
    )
    pts = np.array([[-100.0, 0.0], [-100.0, 140.0], [0.0, 85.0], [80.0, 100.0 + float(coast.offset(80.0)) + 20.0]])
    colours = chart_colours(coast, pts)
    assert tuple(colours[0]) == WATER_RGB and tuple(colours[1]) == LAND_RGB and tuple(colours[2]) == PIER_RGB
    assert tuple(colours[3]) != LAND_RGB


@pytest.mark.slow
def test_harbour_chart_shows_water_under_the_usvs_and_land_beyond_the_quay(tmp_path: Path) -> None:
    path = harbour_chart(tmp_path, 0)
    assert path is not None
    source = GeoTiff(path)
    config = HarbourConfig()
    harbour = HarbourWorld(config, 0)
    coast = harbour.layout.coast
    assert coast is not None
    scene = config.scene
    enu = EnuFrame(scene.origin_lat_deg, scene.origin_lon_deg, scene.origin_alt_m)
    inland = np.array([-np.sin(coast.angle), np.cos(coast.angle)])
    water = np.array(WATER_RGB[::-1], float)
    for point, wet in ((np.asarray(coast.foot) - 40 * inland, True), (np.asarray(coast.foot) + 40 * inland, False)):
        lat, lon, _ = enu.to_wgs84([point[0], point[1], 0.0])
        pixel = pixel_at(source, lat, lon, 18)[:3].astype(float)
        assert (np.abs(pixel - water).max() < 20) == wet, (point, pixel)
    source.close()
