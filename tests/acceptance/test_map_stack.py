"""The map on the shipped stack (``python -m services.stack``, what ``make demo`` runs) in Chromium.

- the demo's base layer (the simulated world's orthophoto) is on screen under the assets, and vehicles seen in
  the UAV's video and localized lie on the road the map draws, within their localization error;
- an MGRS reference typed in the search box centres the map on that point (checked in UTM with pyproj);
- a zone imported from KML raises the same alerts as the same zone drawn by hand;
- a KML exported from the workstation opens back with the same objects.
"""

from __future__ import annotations

import math
import re
from datetime import datetime
from pathlib import Path
from typing import Any

import cv2
import mgrs
import morecantile
import numpy as np
import pytest
from pyproj import Transformer

from bench.support.polling import wait_until
from services.backend.overlays.features import Feature
from services.backend.overlays.kml import read_kml, write_kml
from services.sim.world.texture import ALBEDO_BGR, Material
from tests.acceptance.shipped import Stack

pytestmark = [pytest.mark.slow, pytest.mark.browser, pytest.mark.timeout(900)]

TMS = morecantile.tms.get("WebMercatorQuad")
TO_MERCATOR = Transformer.from_crs("EPSG:4326", "EPSG:3857", always_xy=True)
ASPHALT = np.array(ALBEDO_BGR[Material.ASPHALT], float)
PAINT = np.array(ALBEDO_BGR[Material.PAINT], float)
ORTHO = "world-orthophoto"


def go_to(page: Any, text: str) -> None:
    page.fill("#map-search", text)
    page.press("#map-search", "Enter")


def map_centre(page: Any) -> tuple[float, float]:
    """The map's centre pixel in the page."""
    box = page.locator("#map").bounding_box()
    return box["x"] + box["width"] / 2, box["y"] + box["height"] / 2


def tiles_loaded(page: Any) -> bool:
    return bool(
        page.evaluate(
            "() => { const t = [...document.querySelectorAll('.basemap-tiles img')].filter((i) => i.offsetParent);"
            " return t.length > 0 && t.every((i) => i.classList.contains('leaflet-tile-loaded')); }"
        )
    )


def mosaic(stack: Stack, lat: float, lon: float, z: int = 19) -> tuple[np.ndarray, float, float, float]:
    """The 3 x 3 orthophoto tiles the map draws around (lat, lon): image, the point's column and row, m/px."""
    centre = TMS.tile(lon, lat, z)
    image = np.zeros((768, 768, 3), np.uint8)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            status, body = stack.api(f"/api/v1/basemaps/{ORTHO}/{z}/{centre.x + dx}/{centre.y + dy}", raw=True)
            if status == 200:
                tile = cv2.imdecode(np.frombuffer(body, np.uint8), cv2.IMREAD_COLOR)
                image[(dy + 1) * 256 : (dy + 2) * 256, (dx + 1) * 256 : (dx + 2) * 256] = tile
    b = TMS.xy_bounds(centre)
    size = (b.right - b.left) / 256
    x, y = TO_MERCATOR.transform(lon, lat)
    col, row = (x - b.left) / size + 256, (b.top - y) / size + 256
    return image, col, row, size * math.cos(math.radians(lat))


def road_distance_m(stack: Stack, lat: float, lon: float) -> float:
    """Ground distance (m) from (lat, lon) to the nearest road pixel of the map's orthophoto (inf: none near)."""
    image, col, row, metres_per_px = mosaic(stack, lat, lon)
    road = is_road(image.reshape(-1, 3).astype(float)).reshape(image.shape[:2])
    rows, cols = np.nonzero(road)
    if not len(rows):
        return math.inf
    return float(np.min(np.hypot(rows + 0.5 - row, cols + 0.5 - col)) * metres_per_px)


def is_road(pixels: np.ndarray) -> np.ndarray:
    """Asphalt or lane paint (BGR rows), as the orthophoto draws roads and the parking lot."""
    asphalt = np.abs(pixels - ASPHALT).max(axis=1) < 24
    paint = np.abs(pixels - PAINT).max(axis=1) < 30
    return asphalt | paint


def vehicles_seen(stack: Stack, minimum: int) -> list[dict[str, Any]]:
    """Vehicles the UAV's camera saw (localized from its video); [] until there are ``minimum``."""
    items = stack.api("/api/v1/objects?label=vehicle&asset=uav1&limit=200")["items"]
    found = [o for o in items if o["fixes"] >= 1]
    return found[:30] if len(found) >= minimum else []


def test_the_demo_base_layer_is_under_the_assets_and_its_roads_carry_the_vehicles(
    stack: Stack, page: Any, shots: Path
) -> None:
    listed = stack.api("/api/v1/basemaps")
    assert {b["id"] for b in listed["items"]} >= {ORTHO, "harbour-chart"}, listed
    page.wait_for_selector("#asset-list [data-asset='uav1']", timeout=60_000)
    page.click("#asset-list [data-asset='uav1'] .asset-name")
    assert wait_until(lambda: tiles_loaded(page), timeout=30), "the orthophoto tiles never loaded"
    # the world's assets (the UAV, which moves, and the mast) stand on loaded orthophoto tiles
    over = page.evaluate(
        "() => { const tiles = [...document.querySelectorAll('.basemap-tiles img.leaflet-tile-loaded')]"
        ".map((i) => i.getBoundingClientRect());"
        " return [...document.querySelectorAll('.asset-icon')].map((a) => { const r = a.getBoundingClientRect();"
        " const x = r.left + r.width / 2, y = r.top + r.height / 2;"
        " return tiles.some((t) => t.left <= x && x < t.right && t.top <= y && y < t.bottom); }); }"
    )
    assert sum(over) >= 1, over
    page.screenshot(path=str(shots / "map-demo-orthophoto.png"))

    seen = wait_until(lambda: vehicles_seen(stack, 3), timeout=420, step=3.0)
    assert seen, ("the UAV's camera localized too few vehicles", stack.api("/api/v1/objects?limit=50")["items"][:5])
    gaps = [(road_distance_m(stack, o["position"]["lat"], o["position"]["lon"]), o["ce90_m"]) for o in seen]
    on_road = [d <= max(ce90, 1.0) for d, ce90 in gaps]
    assert sum(on_road) >= 0.8 * len(on_road), gaps
    # not by chance: points spread over the world as far from their own position are on a road far less often
    rng = np.random.default_rng(3)
    lat0, lon0 = seen[0]["position"]["lat"], seen[0]["position"]["lon"]
    radius = float(np.median([ce90 for _, ce90 in gaps]))
    chance = [
        road_distance_m(stack, lat0 + dlat, lon0 + dlon) <= max(radius, 1.0)
        for dlat, dlon in rng.uniform(-0.002, 0.002, (12, 2))
    ]
    assert np.mean(chance) < np.mean(on_road) - 0.3, (chance, gaps)


def test_an_mgrs_reference_typed_in_the_search_centres_the_map_there(stack: Stack, page: Any) -> None:
    lat, lon = 38.10452, 23.78633
    reference = mgrs.MGRS().toMGRS(lat, lon, MGRSPrecision=5)
    spaced = f"{reference[:3]} {reference[3:5]} {reference[5:10]} {reference[10:]}"
    go_to(page, spaced)
    page.wait_for_selector(".search-result", timeout=10_000)
    for _ in range(3):
        page.click(".leaflet-control-zoom-in")
        page.wait_for_timeout(400)
    page.select_option("#coordinate-format", "utm")
    x, y = map_centre(page)
    page.mouse.move(x + 0.5, y + 0.5)
    shown = page.inner_text("#cursor-position")
    m = re.fullmatch(r"(\d+)([NS]) (\d+) (\d+)", shown.strip())
    assert m, shown
    zone, easting, northing = int(m[1]), float(m[3]), float(m[4])
    # the MGRS reference's own UTM square (1 m), by pyproj: the map's centre lies in it (within a pixel)
    ref_lat, ref_lon = mgrs.MGRS().toLatLon(reference)
    e0, n0 = Transformer.from_crs("EPSG:4326", f"EPSG:326{zone}", always_xy=True).transform(ref_lon, ref_lat)
    assert zone == 34 and m[2] == "N"
    assert abs(easting - e0) <= 1.5 and abs(northing - n0) <= 1.5, (shown, e0, n0)
    page.select_option("#coordinate-format", "mgrs")
    assert page.inner_text("#cursor-position").replace(" ", "")[:8] == reference[:8]


def zone_alerts(stack: Stack, zone_id: str) -> dict[str, dict[str, Any]]:
    items = stack.api("/api/v1/alerts?limit=500")["items"]
    return {a["event_id"]: a for a in items if a.get("zone_id") == zone_id}


def test_a_kml_zone_imported_alerts_like_the_same_zone_drawn_by_hand(stack: Stack, page: Any, tmp_path: Path) -> None:
    # around what the fixed mast camera sees: people keep walking through its view, where the UAV flies on
    seen = wait_until(lambda: stack.api("/api/v1/objects?asset=mast1&limit=20")["items"], timeout=420, step=3.0)
    assert seen, "the mast camera localized no object"
    p = seen[0]["position"]
    go_to(page, f"{p['lat']:.6f}, {p['lon']:.6f}")
    page.wait_for_selector(".search-result", timeout=10_000)
    page.keyboard.press("Escape")
    x, y = map_centre(page)
    before = {z["id"] for z in stack.api("/api/v1/zones")["items"]}
    page.click("#map", position={"x": 5, "y": 5})  # the page has the keyboard, no field has
    page.keyboard.press("z")
    for dx, dy in ((-220, -220), (220, -220), (220, 220), (-220, 220)):
        page.mouse.click(x + dx, y + dy)
    page.keyboard.press("Enter")
    drawn = wait_until(lambda: [z for z in stack.api("/api/v1/zones")["items"] if z["id"] not in before], timeout=10)
    assert drawn, "the zone drawn by hand was not saved"
    hand = drawn[0]
    kml = tmp_path / "same-zone.kml"
    ring = hand["geometry"]["coordinates"]
    kml.write_bytes(
        write_kml("zone", [("zone", "Zones", [Feature("imported twin", {"type": "Polygon", "coordinates": ring}, {})])])
    )
    page.click("#tool-overlays")
    page.set_input_files("#import-file", str(kml))
    page.select_option("#import-target", "zones")
    page.click("#import-submit")
    page.wait_for_function(
        "() => /zone imported/.test(document.getElementById('import-result').textContent)", timeout=15_000
    )
    page.keyboard.press("Escape")
    twin = next(z for z in stack.api("/api/v1/zones")["items"] if z["name"] == "imported twin")
    assert twin["geometry"] == hand["geometry"] and twin["severity"] == hand["severity"]

    def both() -> list[str]:
        a, b = zone_alerts(stack, hand["id"]), zone_alerts(stack, twin["id"])
        return [e for e in a if e in b]

    common = wait_until(both, timeout=240, step=3.0)
    assert common, "no object raised an alert in both zones"
    hand_alert, twin_alert = zone_alerts(stack, hand["id"])[common[0]], zone_alerts(stack, twin["id"])[common[0]]
    for key in ("kind", "severity", "label", "asset"):
        assert hand_alert[key] == twin_alert[key], key
    assert hand_alert["kind"] == "zone_entry"


def test_a_kml_exported_from_the_workstation_opens_back_with_the_same_objects(
    stack: Stack, page: Any, tmp_path: Path
) -> None:
    page.click("#tool-overlays")
    page.select_option("#export-window", "3600")
    page.select_option("#export-format", "kml")
    with page.expect_download(timeout=60_000) as download:
        page.click("#export-submit")
    saved = tmp_path / download.value.suggested_filename
    download.value.save_as(saved)
    assert saved.suffix == ".kml"
    back = {f.ident: f for f in read_kml(saved.read_bytes()).features if f.properties.get("event_id")}
    assert back, "the export holds the objects seen in the last hour"
    for ident, f in list(back.items())[:30]:
        o = stack.api(f"/api/v1/objects/{ident}")
        assert f.properties["object_id"] == o["object_id"] and f.properties["label"] == o["label"]
        assert f.begin == datetime.fromisoformat(o["first_seen"])
        if datetime.fromisoformat(o["last_seen"]) == f.end:  # not updated since the export
            assert f.geometry["coordinates"][:2] == pytest.approx([o["position"]["lon"], o["position"]["lat"]])
    page.set_input_files("#import-file", str(saved))
    page.select_option("#import-target", "layer")
    page.fill("#import-name", "exported objects")
    page.click("#import-submit")
    page.wait_for_function(
        "() => /Layer exported objects imported/.test(document.getElementById('import-result').textContent)",
        timeout=30_000,
    )
    page.keyboard.press("Escape")
    layer = next(item for item in stack.api("/api/v1/overlays")["items"] if item["name"] == "exported objects")
    features = stack.api(f"/api/v1/overlays/{layer['id']}")["features"]
    reopened = {
        f["id"] for f in features if f["properties"].get("kind") == "reference" and f["properties"].get("event_id")
    }
    assert reopened == set(back)
    assert page.locator(".leaflet-control-layers-overlays", has_text="Layer: exported objects").count() == 1
