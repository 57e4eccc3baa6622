"""A GeoTIFF orthophoto, tiled on the fly into Web Mercator tiles through rasterio (GDAL).

For each tile the image window under it is read at about the tile's resolution (GDAL reads an overview at low
zooms), warped to the tile (bilinear; the image's mask or nodata becomes transparency), encoded (JPEG where the tile
is all image, PNG with transparency at its edges) and kept in a small cache. Any projected or geographic CRS GDAL
knows is accepted; 8-bit grey, RGB or RGBA images are served. Large images read fast at low zooms only with
overviews (``gdaladdo``, or a Cloud Optimized GeoTIFF).
"""

from __future__ import annotations

import functools
import math
import threading
from pathlib import Path

import cv2
import morecantile
import numpy as np
import rasterio
from affine import Affine
from rasterio.enums import ColorInterp, Resampling
from rasterio.errors import RasterioError, WindowError
from rasterio.transform import from_bounds as from_bounds_transform
from rasterio.warp import reproject, transform_bounds
from rasterio.windows import Window, from_bounds

from services.backend.basemaps.tiles import MEDIA_TYPES, LayerInfo, Tile, TileSourceError, check_zooms, clamp_bounds

TILE_PX = 256
CACHE_TILES = 512
JPEG = [cv2.IMWRITE_JPEG_QUALITY, 88]
PNG = [cv2.IMWRITE_PNG_COMPRESSION, 1]
READ_MARGIN = 1.25
"""A tile's footprint is read at up to this many image pixels per tile pixel before warping."""
MERCATOR_Z0_M = 2 * math.pi * 6378137.0 / TILE_PX
"""Web Mercator metres per pixel at zoom 0."""
_TMS = morecantile.tms.get("WebMercatorQuad")


class GeoTiff:
    """One GeoTIFF, opened once per thread (rasterio datasets are not shared between threads)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._local = threading.local()
        self._lock = threading.Lock()
        self._open: list[rasterio.DatasetReader] = []
        try:
            self.info = self._describe(self._dataset())
        except RasterioError as exc:
            self.close()
            raise TileSourceError(f"not a readable GeoTIFF: {exc}") from exc
        except TileSourceError:
            self.close()
            raise
        self._cached = functools.lru_cache(maxsize=CACHE_TILES)(self._render)

    def _dataset(self) -> rasterio.DatasetReader:
        ds: rasterio.DatasetReader | None = getattr(self._local, "ds", None)
        if ds is None:
            ds = rasterio.open(self.path)
            self._local.ds = ds
            with self._lock:
                self._open.append(ds)
        return ds

    def _describe(self, ds: rasterio.DatasetReader) -> LayerInfo:
        if ds.crs is None:
            raise TileSourceError("it has no coordinate reference system (not georeferenced)")
        if ds.count not in (1, 3, 4):
            raise TileSourceError(f"it has {ds.count} bands; an orthophoto has 1 (grey), 3 (RGB) or 4 (RGBA)")
        if any(dt != "uint8" for dt in ds.dtypes):
            raise TileSourceError(f"its bands are {ds.dtypes[0]}; convert it to 8-bit (gdal_translate -ot Byte -scale)")
        bounds = clamp_bounds(transform_bounds(ds.crs, "EPSG:4326", *ds.bounds, densify_pts=21))
        west, south, east, north = bounds
        lat = math.radians((south + north) / 2)
        width_m = abs(ds.res[0]) * (1.0 if ds.crs.is_projected else 111_320.0 * math.cos(lat))
        pixel_merc = width_m / math.cos(lat)
        max_zoom = max(0, math.ceil(math.log2(MERCATOR_Z0_M / pixel_merc)))
        span_px = max(ds.width, ds.height)
        min_zoom = max(0, max_zoom - max(0, math.ceil(math.log2(span_px / TILE_PX))))
        tags = ds.tags()
        info = LayerInfo(
            name=tags.get("TIFFTAG_DOCUMENTNAME") or tags.get("name") or self.path.stem,
            kind="raster",
            source="geotiff",
            tile_format="png",
            min_zoom=check_zooms(min(min_zoom, max_zoom), min(max_zoom, 24))[0],
            max_zoom=min(max_zoom, 24),
            bounds=(west, south, east, north),
            attribution=tags.get("TIFFTAG_COPYRIGHT") or tags.get("attribution") or "",
        )
        return info

    def tile(self, z: int, x: int, y: int) -> Tile | None:
        """The tile at XYZ: JPEG inside the image, PNG with transparency at its edges; None when it misses it."""
        data = self._cached(z, x, y)
        if data is None:
            return None
        return Tile(data, MEDIA_TYPES["jpg" if data.startswith(b"\xff\xd8") else "png"])

    def _render(self, z: int, x: int, y: int) -> bytes | None:
        west, south, east, north = self.info.bounds
        b = _TMS.bounds(morecantile.Tile(x, y, z))
        if b.right <= west or b.left >= east or b.top <= south or b.bottom >= north:
            return None
        xy = _TMS.xy_bounds(morecantile.Tile(x, y, z))
        ds = self._dataset()
        # the tile's footprint in the image, read at about the tile's resolution (GDAL picks the overview)
        left, bottom, right, top = transform_bounds("EPSG:3857", ds.crs, xy.left, xy.bottom, xy.right, xy.top)
        full = Window(0, 0, ds.width, ds.height)
        try:
            win = from_bounds(left, bottom, right, top, ds.transform).round_offsets().round_lengths()
            win = Window(win.col_off - 1, win.row_off - 1, win.width + 2, win.height + 2).intersection(full)
        except WindowError:
            return None
        step = max(1.0, max(win.width, win.height) / (TILE_PX * READ_MARGIN))
        out_h, out_w = max(1, math.ceil(win.height / step)), max(1, math.ceil(win.width / step))
        colour_bands = [i for i, c in enumerate(ds.colorinterp, 1) if c != ColorInterp.alpha][:3]
        src = ds.read(
            colour_bands, window=win, out_shape=(len(colour_bands), out_h, out_w), resampling=Resampling.average
        )
        mask = ds.dataset_mask(window=win, out_shape=(out_h, out_w))
        src_transform = ds.window_transform(win) @ Affine.scale(win.width / out_w, win.height / out_h)
        dst_transform = from_bounds_transform(xy.left, xy.bottom, xy.right, xy.top, TILE_PX, TILE_PX)
        bands = np.zeros((len(colour_bands) + 1, TILE_PX, TILE_PX), np.uint8)
        warp = {
            "src_transform": src_transform,
            "src_crs": ds.crs,
            "dst_transform": dst_transform,
            "dst_crs": "EPSG:3857",
        }
        reproject(np.concatenate([src, mask[None]]), bands, resampling=Resampling.bilinear, **warp)
        alpha = bands[-1]
        if not alpha.any():
            return None
        colour = bands[:-1]
        rgb = np.repeat(colour, 3, axis=0) if len(colour) == 1 else colour
        opaque = bool((alpha > 127).all())
        planes = [rgb[2], rgb[1], rgb[0]] if opaque else [rgb[2], rgb[1], rgb[0], np.where(alpha > 127, 255, 0)]
        image = np.dstack(planes).astype(np.uint8)
        ok, encoded = cv2.imencode(*((".jpg", image, JPEG) if opaque else (".png", image, PNG)))
        if not ok:
            raise TileSourceError("tile encoding failed")
        return encoded.tobytes()

    def close(self) -> None:
        """Close every thread's dataset."""
        with self._lock:
            for ds in self._open:
                ds.close()
            self._open.clear()
        self._local = threading.local()
