"""Offline base layers: MBTiles, PMTiles and GeoTIFF sources, and the folder catalogue."""

from __future__ import annotations

import gzip
from pathlib import Path

import cv2
import mapbox_vector_tile
import numpy as np
import pytest
from pyproj import Transformer

from services.backend.basemaps.catalogue import Catalogue, file_id
from services.backend.basemaps.geotiff import GeoTiff
from services.backend.basemaps.mbtiles import MbTiles
from services.backend.basemaps.pmtiles_file import PmTiles
from services.backend.basemaps.tiles import TileSourceError, sniff_format
from tests.fixtures import tilesets


def decode(data: bytes) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    assert img is not None
    return img


def test_raster_mbtiles_reads_xyz_rows_from_tms_storage(tmp_path: Path) -> None:
    where = tilesets.raster_mbtiles(tmp_path / "r.mbtiles")
    src = MbTiles(tmp_path / "r.mbtiles")
    info = src.info
    assert (info.kind, info.tile_format, info.min_zoom, info.max_zoom) == ("raster", "png", 12, 14)
    assert info.name == "Test raster" and info.attribution == "test data" and info.bounds == (23.7, 38.0, 23.9, 38.2)
    z, x, y = where[0]
    tile = src.tile(z, x, y)
    assert tile is not None and tile.media_type == "image/png" and tile.encoding is None
    assert tuple(decode(tile.data)[10, 10]) == (200, 90, 30)
    assert src.tile(z, x, (1 << z) - 1 - y) is None  # the TMS row itself is not the XYZ row
    src.close()


def test_vector_mbtiles_keeps_gzip_and_lists_layers_and_derives_bounds(tmp_path: Path) -> None:
    where = tilesets.vector_mbtiles(tmp_path / "v.mbtiles")
    src = MbTiles(tmp_path / "v.mbtiles")
    assert (src.info.kind, src.info.vector_layers) == ("vector", ("roads",))
    west, south, east, north = src.info.bounds
    assert west < tilesets.CENTRE[0] < east and south < tilesets.CENTRE[1] < north
    tile = src.tile(*where[-1])
    assert tile is not None and tile.encoding == "gzip" and tile.media_type == "application/vnd.mapbox-vector-tile"
    assert "roads" in mapbox_vector_tile.decode(gzip.decompress(tile.data))
    src.close()


@pytest.mark.parametrize("vector", [False, True])
def test_pmtiles_raster_and_vector(tmp_path: Path, vector: bool) -> None:
    where = tilesets.pmtiles(tmp_path / "p.pmtiles", vector=vector)
    src = PmTiles(tmp_path / "p.pmtiles")
    assert src.info.kind == ("vector" if vector else "raster") and src.info.name == "Test pm"
    assert (src.info.min_zoom, src.info.max_zoom) == (12, 14)
    assert src.info.bounds == pytest.approx((23.7, 38.0, 23.9, 38.2))
    tile = src.tile(*where[0])
    assert tile is not None
    if vector:
        assert tile.encoding == "gzip" and src.info.vector_layers == ("roads",)
    else:
        assert tuple(decode(tile.data)[0, 0]) == (30, 160, 30)
    assert src.tile(3, 0, 0) is None
    src.close()


def test_geotiff_tiles_land_where_the_image_is(tmp_path: Path) -> None:
    tilesets.geotiff(tmp_path / "o.tif")
    src = GeoTiff(tmp_path / "o.tif")
    info = src.info
    assert info.kind == "raster" and info.source == "geotiff" and info.max_zoom == 18 and info.min_zoom == 17
    # the image's west half is red, its east half green: the tile pixel over a point 25 m inside each half
    to_ll = Transformer.from_crs("EPSG:32634", "EPSG:4326", always_xy=True)
    for easting, want in ((733025.0, (0, 0, 220, 255)), (733175.0, (0, 180, 0, 255))):
        lon, lat = to_ll.transform(easting, 4220000 - 100.0)
        t = tilesets.TMS.tile(lon, lat, 18)
        tile = src.tile(t.z, t.x, t.y)
        assert tile is not None
        img = decode(tile.data)
        b = tilesets.TMS.bounds(t)
        col = int((lon - b.left) / (b.right - b.left) * 256)
        north = tilesets.TMS.xy_bounds(t)
        _, y = Transformer.from_crs("EPSG:4326", "EPSG:3857", always_xy=True).transform(lon, lat)
        row = int((north.top - y) / (north.top - north.bottom) * 256)
        assert tuple(img[row, col]) == want
    corner = tilesets.TMS.tile(info.bounds[0], info.bounds[3], 18)
    edge = decode(src.tile(corner.z, corner.x, corner.y).data)  # type: ignore[union-attr]
    assert edge[0, 0, 3] == 0  # outside the image: transparent
    assert src.tile(10, 0, 0) is None
    src.close()


def test_bad_files_are_refused_with_a_reason(tmp_path: Path) -> None:
    (tmp_path / "junk.mbtiles").write_bytes(b"not sqlite at all" * 100)
    (tmp_path / "junk.pmtiles").write_bytes(b"hello world" * 20)
    (tmp_path / "empty.pmtiles").write_bytes(b"")
    tilesets.geotiff(tmp_path / "nocrs.tif", crs=None)
    tilesets.geotiff(tmp_path / "deep.tif", dtype="uint16")
    tilesets.geotiff(tmp_path / "two.tif", bands=2)
    cases = {
        "junk.mbtiles": (MbTiles, "not a readable MBTiles"),
        "junk.pmtiles": (PmTiles, "not a PMTiles version 3"),
        "empty.pmtiles": (PmTiles, "empty"),
        "nocrs.tif": (GeoTiff, "no coordinate reference system"),
        "deep.tif": (GeoTiff, "8-bit"),
        "two.tif": (GeoTiff, "2 bands"),
    }
    for name, (opener, reason) in cases.items():
        with pytest.raises(TileSourceError, match=reason):
            opener(tmp_path / name)


def test_catalogue_follows_the_folder(tmp_path: Path) -> None:
    now = [0.0]
    folder = tmp_path / "maps"
    folder.mkdir()
    cat = Catalogue([folder, tmp_path / "missing"], clock=lambda: now[0])
    assert cat.entries() == ([], [])
    tilesets.raster_mbtiles(folder / "Athens Roads.mbtiles")
    (folder / "broken.pmtiles").write_bytes(b"x" * 200)
    (folder / "notes.txt").write_text("ignored")
    assert cat.entries() == ([], [])  # not rescanned yet
    now[0] += 5
    entries, problems = cat.entries()
    assert [e.ident for e in entries] == ["athens-roads"]
    assert [p.file for p in problems] == ["broken.pmtiles"] and "PMTiles" in problems[0].error
    first = entries[0]
    (folder / "Athens Roads.mbtiles").unlink()
    tilesets.raster_mbtiles(folder / "Athens Roads.mbtiles", zooms=range(10, 12))
    now[0] += 5
    again = cat.get("athens-roads")
    assert again is not None and again.source.info.max_zoom == 11 and again.version != first.version
    (folder / "Athens Roads.mbtiles").unlink()
    now[0] += 5
    assert cat.get("athens-roads") is None
    cat.close()


def test_ids_and_sniffing() -> None:
    assert file_id(Path("Athens Ortho 2024.tif")) == "athens-ortho-2024" and file_id(Path("###.mbtiles")) == "layer"
    assert sniff_format(tilesets.png((0, 0, 0), 8)) == "png" and sniff_format(tilesets.mvt()) == "pbf"
    assert sniff_format(b"\xff\xd8\xff") == "jpg" and sniff_format(b"RIFF\0\0\0\0WEBP") == "webp"
    assert sniff_format(b"GIF89a") is None
