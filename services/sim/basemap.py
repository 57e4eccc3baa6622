"""The demo's base layers, drawn from the simulated scenes themselves so that the map shows what the cameras see.

- ``world-orthophoto.tif``: the camera world's ground texture (terrain shading, grass, roads with their markings,
  the parking lot, building roofs) as a north-up orthophoto in the world's own map frame, the very raster the
  simulated cameras render their frames from;
- ``harbour-chart.tif``: the harbour's water, quay, land, pier and buildings from its coast model, in a
  transverse Mercator frame at the harbour's origin.

Both are tiled, compressed GeoTIFFs with overviews; the back end tiles them into Web Mercator on the fly.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
import rasterio
from rasterio.crs import CRS
from rasterio.enums import Resampling
from rasterio.transform import from_origin

from services.sim.harbour.coast import LAND_DEPTH_M, Coast
from services.sim.harbour.config import HarbourConfig
from services.sim.harbour.geo import EnuFrame
from services.sim.harbour.world import HarbourWorld
from services.sim.world.config import WorldConfig
from services.sim.world.mapframe import MapFrame
from services.sim.world.scene import get_world

logger = logging.getLogger(__name__)

WORLD_FILE = "world-orthophoto.tif"
HARBOUR_FILE = "harbour-chart.tif"
OVERVIEWS = (2, 4, 8, 16)
HARBOUR_HALF_M = 450.0
HARBOUR_RES_M = 0.5
WATER_RGB = (28, 72, 104)
QUAY_RGB = (120, 116, 108)
LAND_RGB = (168, 160, 138)
PIER_RGB = (150, 146, 138)
ROOF_RGB = (96, 92, 96)
QUAY_EDGE_M = 1.5
ATTRIBUTION = "INUS simulated world"


def write_geotiff(path: Path, rgb: np.ndarray, proj4: str, x_min: float, y_max: float, res: float, name: str) -> Path:
    """A north-up RGB uint8 image (rows from the north) as a tiled JPEG GeoTIFF with overviews."""
    height, width, _ = rgb.shape
    profile = {
        "driver": "GTiff",
        "width": width,
        "height": height,
        "count": 3,
        "dtype": "uint8",
        "crs": CRS.from_proj4(proj4),
        "transform": from_origin(x_min, y_max, res, res),
        "tiled": True,
        "blockxsize": 256,
        "blockysize": 256,
        "compress": "jpeg",
        "photometric": "ycbcr",
        "jpeg_quality": 90,
    }
    with rasterio.open(path, "w", **profile) as ds:
        ds.write(np.moveaxis(rgb, 2, 0))
        ds.update_tags(name=name, attribution=ATTRIBUTION)
        ds.build_overviews(list(OVERVIEWS), Resampling.average)
    logger.info("wrote %s (%dx%d px at %.2f m)", path, width, height, res)
    return path


def world_orthophoto(out_dir: Path, seed: int) -> Path:
    """The camera world's ground texture (level 0 of its albedo pyramid) as an orthophoto."""
    world = get_world(WorldConfig(seed=seed))
    tex = world.textures
    rgb = np.ascontiguousarray(tex.albedo[0][:, :, ::-1])
    return write_geotiff(
        out_dir / WORLD_FILE, rgb, world.frame.proj4, tex.x_min, tex.y_max, tex.res, "Simulated world orthophoto"
    )


def _in_box(u: np.ndarray, v: np.ndarray, cu: float, cv: float, half_u: float, half_v: float) -> np.ndarray:
    return (np.abs(u - cu) <= half_u) & (np.abs(v - cv) <= half_v)


def chart_colours(coast: Coast, enu_xy: np.ndarray) -> np.ndarray:
    """RGB (..., 3) of ENU points (..., 2): water, quay edge, land, pier and building roofs of ``coast``."""
    u, v = coast.to_coast(enu_xy)
    margin = coast.water_margin(enu_xy)
    out = np.empty((*u.shape, 3), np.uint8)
    out[...] = WATER_RGB
    land = margin < 0
    out[land] = LAND_RGB
    shore = coast.offset(u)
    out[land & (v - shore < QUAY_EDGE_M) & (v >= shore)] = QUAY_RGB
    base = float(coast.offset(coast.pier_u))
    pier = _in_box(u, v, coast.pier_u, base - coast.pier_length / 2, coast.pier_width / 2, coast.pier_length / 2)
    out[pier] = PIER_RGB
    for bu, bv, length, depth, _height in coast.buildings:
        out[_in_box(u, v, bu, float(coast.offset(bu)) + bv, length / 2, depth / 2)] = ROOF_RGB
    return out


def harbour_chart(out_dir: Path, seed: int) -> Path | None:
    """The harbour's coast as a chart (None for a harbour without a quay)."""
    config = HarbourConfig()
    harbour = HarbourWorld(config, seed)
    coast = harbour.layout.coast
    if coast is None:
        return None
    scene = config.scene
    enu = EnuFrame(scene.origin_lat_deg, scene.origin_lon_deg, scene.origin_alt_m)
    frame = MapFrame(scene.origin_lat_deg, scene.origin_lon_deg)
    inland = np.array([-math.sin(coast.angle), math.cos(coast.angle)])
    centre = np.asarray(coast.foot) + inland * (LAND_DEPTH_M / 2)
    n = int(2 * HARBOUR_HALF_M / HARBOUR_RES_M)
    x_min, y_max = float(centre[0]) - HARBOUR_HALF_M, float(centre[1]) + HARBOUR_HALF_M
    xs = x_min + (np.arange(n) + 0.5) * HARBOUR_RES_M
    ys = y_max - (np.arange(n) + 0.5) * HARBOUR_RES_M
    gx, gy = np.meshgrid(xs, ys)
    lat, lon = frame.to_geodetic(gx.ravel(), gy.ravel())
    points = enu.to_enu(np.column_stack([lat, lon, np.full(lat.shape, scene.origin_alt_m)]))[:, :2]
    rgb = chart_colours(coast, points.reshape(n, n, 2))
    return write_geotiff(
        out_dir / HARBOUR_FILE, rgb, frame.proj4, x_min, y_max, HARBOUR_RES_M, "Simulated harbour chart"
    )


def write_basemaps(out_dir: str | Path, world_seed: int = 7, harbour_seed: int = 0) -> dict[str, Path]:
    """Write both base layers into ``out_dir``; returns what was written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = {"world orthophoto": world_orthophoto(out, world_seed)}
    chart = harbour_chart(out, harbour_seed)
    if chart is not None:
        written["harbour chart"] = chart
    return written
