"""The map's tools in headless Chromium: offline base layers (raster, vector, orthophoto), coordinates in four
formats copied with a click, the search box, measuring against pyproj and pygeomag, range rings, overlays."""

from __future__ import annotations

import json
import re
import uuid
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import mgrs
import pytest
from pygeomag import GeoMag
from pyproj import Geod, Transformer

from bench.support.polling import wait_until
from tests.e2e import messages as m
from tests.e2e.conftest import login
from tests.e2e.harness import FAST, Platform, start_platform
from tests.fixtures import tilesets
from tests.fixtures.mosquitto import DevBroker

pytestmark = pytest.mark.browser

ASSET = "uav1"
HOME_LONLAT = (m.HOME[1], m.HOME[0])


@pytest.fixture(scope="module")
def mapped(mqtt_dev_broker: DevBroker, mongo_uri: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Platform]:
    """The platform with an MBTiles map, a vector PMTiles and a GeoTIFF orthophoto around the asset's home."""
    folder = tmp_path_factory.mktemp("basemaps")
    tilesets.raster_mbtiles(folder / "streets.mbtiles", zooms=range(12, 16), centre=HOME_LONLAT, ring=3)
    tilesets.pmtiles(folder / "roads.pmtiles", vector=True, centre=HOME_LONLAT, ring=3)
    e, n = Transformer.from_crs("EPSG:4326", "EPSG:32634", always_xy=True).transform(*HOME_LONLAT)
    tilesets.geotiff(folder / "ortho.tif", origin=(e - 100, n + 100))
    p = start_platform(
        mqtt_dev_broker.host, mqtt_dev_broker.port, mongo_uri, video=None, tuning={**FAST, "basemap_dirs": [folder]}
    )
    try:
        p.publish(m.status(ASSET, "eo", None), retain=True)
        p.publish(m.telemetry(ASSET))
        yield p
    finally:
        p.publisher.publish(f"inus/v1/assets/{ASSET}/status", b"", retain=True)
        p.stop()


@pytest.fixture(scope="module")
def page(browser: Any, mapped: Platform) -> Iterator[Any]:
    context = browser.new_context(viewport={"width": 1600, "height": 900})
    context.grant_permissions(["clipboard-read", "clipboard-write"], origin=mapped.url)
    p = context.new_page()
    errors: list[str] = []
    p.on("pageerror", lambda e: errors.append(f"{e}\n{e.stack}"))
    p.goto(mapped.url + "/")
    login(p, "officer")
    p.wait_for_selector(".asset-icon", timeout=10_000)
    try:
        yield p
    finally:
        assert errors == []
        context.close()


def layer_names(page: Any) -> list[str]:
    return [t.strip() for t in page.locator(".leaflet-control-layers label span").all_inner_texts()]


def test_offline_layers_are_offered_and_drawn(page: Any, artifacts: Path) -> None:
    names = layer_names(page)
    assert {"Offline grid", "Test raster", "Test pm", "Orthophoto: ortho"} <= set(names), names
    page.wait_for_function(
        "() => [...document.querySelectorAll('.basemap-tiles img')]"
        ".some((i) => i.classList.contains('leaflet-tile-loaded') && i.naturalWidth === 256)",
        timeout=10_000,
    )
    # the vector map: switch to it and find drawn (non-transparent) pixels on its canvas tiles
    page.locator(".leaflet-control-layers").hover()
    page.locator(".leaflet-control-layers label", has_text="Test pm").click()
    drawn = page.wait_for_function(
        "() => { for (const c of document.querySelectorAll('canvas.leaflet-tile')) {"
        " const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;"
        " for (let i = 3; i < d.length; i += 4) if (d[i] > 0) return true; } return false; }",
        timeout=10_000,
    )
    assert drawn.json_value() is True
    page.screenshot(path=str(artifacts / "map-vector-layer.png"))
    page.locator(".leaflet-control-layers label", has_text="Test raster").click()
    page.mouse.move(10, 10)
    assert json.loads(page.evaluate("localStorage.getItem('inus.settings')"))["baseLayer"] == "streets"


def test_positions_follow_the_chosen_format_and_copy_with_one_click(mapped: Platform, page: Any) -> None:
    lat, lon = m.HOME[0] + 0.001, m.HOME[1] + 0.002
    mapped.publish(m.fix(ASSET, "eo", "walker-m", lat, lon))
    row = "#event-list li[data-id='walker-m'] .coords"
    page.wait_for_selector(row, timeout=5000)
    expected = {
        "dd": f"{lat:.5f}, {lon:.5f}",
        "mgrs": None,
        "utm": None,
        "dms": None,
    }
    e, n = Transformer.from_crs("EPSG:4326", "EPSG:32634", always_xy=True).transform(lon, lat)
    expected["utm"] = f"34N {int(e)} {int(n)}"
    ref = mgrs.MGRS().toMGRS(lat, lon, MGRSPrecision=5)
    expected["mgrs"] = f"{ref[:3]} {ref[3:5]} {ref[5:10]} {ref[10:]}"
    for fmt, text in expected.items():
        page.select_option("#coordinate-format", fmt)
        shown = page.inner_text(row)
        if text is None:
            assert re.fullmatch(r"\d\d°\d\d′\d\d\.\d″N 0\d\d°\d\d′\d\d\.\d″E", shown), shown
        else:
            assert shown == text, (fmt, shown)
    page.click(row)
    assert page.evaluate("navigator.clipboard.readText()") == page.inner_text(row)
    assert page.locator("#event-list li.selected[data-id='walker-m']").count() == 0  # the click copied, nothing else
    page.select_option("#coordinate-format", "mgrs")


def test_search_takes_every_format_and_says_what_it_cannot_read(page: Any) -> None:
    lat, lon = m.HOME[0] - 0.0013, m.HOME[1] + 0.0021
    e, n = Transformer.from_crs("EPSG:4326", "EPSG:32634", always_xy=True).transform(lon, lat)
    for text in (mgrs.MGRS().toMGRS(lat, lon, MGRSPrecision=5), f"34N {e:.0f} {n:.0f}", f"{lat} {lon}"):
        page.fill("#map-search", text)
        page.press("#map-search", "Enter")
        page.wait_for_selector(".search-result", timeout=5000)
        box = page.locator("#map").bounding_box()
        page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        page.select_option("#coordinate-format", "dd")
        shown = [float(v) for v in page.inner_text("#cursor-position").split(",")]
        _, _, gap = Geod(ellps="WGS84").inv(lon, lat, shown[1], shown[0])
        assert gap < 3.0, (text, shown)  # one pixel at zoom 17 is 0.94 m; MGRS at 1 m
        page.select_option("#coordinate-format", "mgrs")
        page.keyboard.press("Escape")
    page.fill("#map-search", "not a place")
    page.press("#map-search", "Enter")
    page.wait_for_function("() => /is not a position/.test(document.getElementById('toast').textContent)")


def test_measuring_gives_geodesic_distance_and_true_and_magnetic_bearings(page: Any) -> None:
    box = page.locator("#map").bounding_box()
    page.click("#tool-measure")
    a = (box["x"] + box["width"] * 0.3, box["y"] + box["height"] * 0.7)
    b = (box["x"] + box["width"] * 0.7, box["y"] + box["height"] * 0.3)
    page.select_option("#coordinate-format", "dd")
    points = []
    for x, y in (a, b):
        page.mouse.move(x, y)
        points.append([float(v) for v in page.inner_text("#cursor-position").split(",")])
        page.mouse.click(x, y)
    panel = page.inner_text("#measure-panel")
    (lat1, lon1), (lat2, lon2) = points
    azimuth, _, distance = Geod(ellps="WGS84").inv(lon1, lat1, lon2, lat2)
    shown = re.search(r"([\d.]+) (k?m) bearing ([\d.]+)° true, ([\d.]+)° magnetic", panel)
    assert shown, panel
    metres = float(shown[1]) * (1000 if shown[2] == "km" else 1)
    assert abs(metres - distance) <= max(2.0, distance * 0.005), (panel, distance)
    assert abs(float(shown[3]) - azimuth % 360) < 0.3, (panel, azimuth)
    today = datetime.now(UTC)
    year = today.year + (today.timetuple().tm_yday - 1) / 365.25
    declination = GeoMag(coefficients_file="wmm/WMM_2025.COF").calculate(glat=lat1, glon=lon1, alt=0, time=year).d
    assert abs(float(shown[4]) - (azimuth - declination) % 360) < 0.35, (panel, declination)
    assert f"WMM2025, {today.date().isoformat()}" in panel
    page.keyboard.press("Escape")
    assert page.locator("#measure-panel").is_hidden()
    page.select_option("#coordinate-format", "mgrs")


def test_range_rings_and_measuring_from_an_asset_to_an_object(mapped: Platform, page: Any) -> None:
    page.click(f"#asset-list [data-asset='{ASSET}'] .asset-name")
    page.locator(".inspect-popup button", has_text="Range rings").click()
    wait_until(lambda: page.locator(".range-label").count() == 4, timeout=5)
    assert page.locator(".range-label").all_inner_texts() == ["250 m", "500 m", "1.00 km", "2.00 km"]
    lat, lon = m.HOME[0] + 0.004, m.HOME[1] + 0.003
    mapped.publish(m.fix(ASSET, "eo", "car-m", lat, lon, label=m.ObjectClass.VEHICLE))
    page.wait_for_selector("#event-list li[data-id='car-m']", timeout=5000)
    page.click("#event-list li[data-id='car-m'] .ev-title")
    page.locator(".inspect-popup button", has_text=f"Measure from {ASSET}").click()
    panel = page.inner_text("#measure-panel")
    _, _, distance = Geod(ellps="WGS84").inv(m.HOME[1], m.HOME[0], lon, lat)
    shown = re.search(r"([\d.]+) (k?m) bearing", panel)
    assert shown, panel
    assert abs(float(shown[1]) * (1000 if shown[2] == "km" else 1) - distance) < 10, (panel, distance)
    assert f"{ASSET} to vehicle car-m" in panel
    page.keyboard.press("Escape")


def test_an_imported_geojson_layer_shows_and_bad_files_say_why(mapped: Platform, page: Any, tmp_path: Path) -> None:
    name = f"routes-{uuid.uuid4().hex[:4]}"
    good = tmp_path / f"{name}.geojson"
    line = [[m.HOME[1], m.HOME[0]], [m.HOME[1] + 0.003, m.HOME[0] + 0.002]]
    good.write_text(
        json.dumps(
            {
                "type": "Feature",
                "properties": {"name": "patrol"},
                "geometry": {"type": "LineString", "coordinates": line},
            }
        )
    )
    page.click("#tool-overlays")
    page.set_input_files("#import-file", str(good))
    page.select_option("#import-target", "layer")
    page.click("#import-submit")
    page.wait_for_function(
        f"() => /Layer {name} imported: 1 features/.test(document.getElementById('import-result').textContent)"
    )
    bad = tmp_path / "swapped.geojson"
    bad.write_text(json.dumps({"type": "Point", "coordinates": [37.9, 123.6]}))
    page.set_input_files("#import-file", str(bad))
    page.click("#import-submit")
    page.wait_for_function(
        "() => /Refused: .*longitude first/s.test(document.getElementById('import-result').textContent)"
    )
    page.keyboard.press("Escape")
    assert f"Layer: {name}" in layer_names(page)
    assert page.locator("path.reference-layer").count() >= 1
