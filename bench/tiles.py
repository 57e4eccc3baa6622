"""Base-layer benchmark: raster tile latency from a large MBTiles, and the map's first full paint after login.

- ``tile_p95_ms``: GET /api/v1/basemaps/{id}/{z}/{x}/{y} of random 256 px JPEG tiles from an MBTiles file of at
  least 100 MB (made here in a temp folder, never kept), through the back end (waitress, bearer token checked
  each request) over keep-alive HTTP. Baselines in the same run: ``raw_sqlite_p95_ms`` (the same tiles read
  straight from the file with sqlite3) and ``http_health_p95_ms`` (the same server answering /health: the bare
  HTTP round trip).
- ``map_first_paint_ms``: headless Chromium logs in and waits until every tile of the visible base layer (the
  demo's world orthophoto, tiled on the fly from its GeoTIFF) is loaded and the asset is on the map; median of
  fresh browser contexts (empty HTTP cache), ``map_first_paint_cold_ms`` the first (back-end tile cache cold too).

Run: .venv/bin/python bench/tiles.py [--quick] (needs webui/dist: make webui). Goals: tile p95 < 20 ms, paint
< 1,500 ms.
"""

from __future__ import annotations

import argparse
import http.client
import json
import logging
import random
import sqlite3
import statistics
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import cv2  # noqa: E402
import morecantile  # noqa: E402
import numpy as np  # noqa: E402

from bench.support.backend import OFFICER, WEBUI_DIST, served_backend  # noqa: E402
from bench.support.browser import headless_chromium  # noqa: E402
from bench.support.servers import servers  # noqa: E402
from services.backend.basemaps.mbtiles import write_mbtiles  # noqa: E402
from services.sim.basemap import world_orthophoto  # noqa: E402
from services.sim.world.config import DEFAULT_ORIGIN_LAT, DEFAULT_ORIGIN_LON  # noqa: E402
from shared.contracts import topics  # noqa: E402
from shared.contracts.assets import AssetKind, AssetStatus, Availability, CameraInfo, StreamState  # noqa: E402
from shared.contracts.base import utc_now  # noqa: E402
from shared.contracts.common import (  # noqa: E402
    AltitudeReference,
    AngleFrame,
    Attitude,
    CameraState,
    GeoPosition,
    GimbalAttitude,
)
from shared.contracts.telemetry import Telemetry, TelemetrySource  # noqa: E402

logger = logging.getLogger("bench.tiles")

TMS = morecantile.tms.get("WebMercatorQuad")
LAYER = "bench-large"
ASSET = "uav1"
KEYS = (
    "quick",
    "mbtiles_mb",
    "tiles_in_file",
    "requests",
    "tile_p50_ms",
    "tile_p95_ms",
    "raw_sqlite_p95_ms",
    "http_health_p95_ms",
    "tile_over_health_p95",
    "map_first_paint_ms",
    "map_first_paint_cold_ms",
    "paint_runs",
    "goal_tile_p95_ms",
    "goal_map_first_paint_ms",
)
"""The keys of the JSON object this bench prints."""
PAINT_DONE = """() => {
  const imgs = [...document.querySelectorAll('.basemap-tiles img')];
  const shown = imgs.filter((i) => i.offsetParent !== null);
  const loaded = shown.length > 0 && shown.every((i) => i.classList.contains('leaflet-tile-loaded'));
  return loaded && document.querySelector('.asset-icon') !== null ? performance.now() : false;
}"""


FAST = {"ingest_batch_wait_ms": 1, "stream_poll_s": 0.05}
"""The shortest batching and stream polling: the asset is on the map as soon as it is stored."""


def over_the_world(asset: str) -> Telemetry:
    """A telemetry sample of ``asset`` 120 m above the demo world's origin, looking 50 degrees down."""
    return Telemetry(
        asset=asset,
        sample_time=utc_now(),
        source=TelemetrySource.SIM,
        position=GeoPosition(
            lat=DEFAULT_ORIGIN_LAT, lon=DEFAULT_ORIGIN_LON, alt_m=120.0, alt_ref=AltitudeReference.HOME
        ),
        platform=Attitude(yaw_deg=45.0, pitch_deg=0.0, roll_deg=0.0),
        gimbal=GimbalAttitude(yaw_deg=0.0, pitch_deg=-50.0, roll_deg=0.0, frame=AngleFrame.PLATFORM),
        camera=CameraState(zoom=1.0, hfov_deg=60.0, vfov_deg=36.0),
    )


def online(asset: str) -> AssetStatus:
    """The asset's retained status: online, one camera without video."""
    camera = CameraInfo(camera="eo", width=1280, height=720, stream=StreamState.OK, whep_url=None)
    return AssetStatus(
        asset=asset, kind=AssetKind.UAV, state=Availability.ONLINE, cameras=[camera], last_telemetry=utc_now()
    )


def percentile(values: list[float], q: float) -> float:
    """The q-quantile (0..1) by linear interpolation."""
    ordered = sorted(values)
    pos = (len(ordered) - 1) * q
    lo = int(pos)
    hi = min(lo + 1, len(ordered) - 1)
    return ordered[lo] + (ordered[hi] - ordered[lo]) * (pos - lo)


def tile_images(rng: np.random.Generator) -> Iterator[bytes]:
    """Endless distinct orthophoto-like 256 px JPEG tiles (smooth terrain plus fine texture), about 30 KB each."""
    coarse = cv2.resize(
        rng.uniform(40, 200, (32, 32, 3)).astype(np.float32), (1024, 1024), interpolation=cv2.INTER_CUBIC
    )
    while True:
        x, y = (int(v) for v in rng.integers(0, 1024 - 256, 2))
        img = coarse[y : y + 256, x : x + 256] + rng.normal(0, 18, (256, 256, 3)).astype(np.float32)
        ok, data = cv2.imencode(".jpg", np.clip(img, 0, 255).astype(np.uint8), [cv2.IMWRITE_JPEG_QUALITY, 85])
        assert ok
        yield data.tobytes()


def tile_keys(min_bytes: int, mean_bytes: int) -> list[tuple[int, int, int]]:
    """Enough tiles around the demo world (zooms 12-18) to reach ``min_bytes``."""
    need = min_bytes // mean_bytes + 1
    keys: list[tuple[int, int, int]] = []
    for z in range(12, 19):
        centre = TMS.tile(DEFAULT_ORIGIN_LON, DEFAULT_ORIGIN_LAT, z)
        half = max(1, int((need / 7) ** 0.5 / 2) + 1)
        for dx in range(-half, half + 1):
            for dy in range(-half, half + 1):
                x, y = centre.x + dx, centre.y + dy
                if 0 <= x < 1 << z and 0 <= y < 1 << z:
                    keys.append((z, x, y))
    return keys


def make_mbtiles(path: Path, min_bytes: int) -> list[tuple[int, int, int]]:
    """An MBTiles of at least ``min_bytes``; returns the tiles it holds."""
    rng = np.random.default_rng(25)
    images = tile_images(rng)
    sample = [next(images) for _ in range(8)]
    keys = tile_keys(min_bytes, int(statistics.fmean(len(s) for s in sample)))
    meta = {"name": "bench", "format": "jpg", "minzoom": "12", "maxzoom": "18"}
    written: list[tuple[int, int, int]] = []

    def tiles() -> Iterator[tuple[int, int, int, bytes]]:
        total = 0
        for key in keys:
            data = next(images)
            total += len(data)
            written.append(key)
            yield (*key, data)
        logger.info("%d tiles, %.1f MB of tile data", len(written), total / 1e6)

    write_mbtiles(path, tiles(), meta)
    return written


def timed_gets(port: int, paths: list[str], token: str) -> list[float]:
    """Latency (ms) of each GET over one keep-alive connection; every answer must be 200."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    headers = {"Authorization": f"Bearer {token}"}
    out: list[float] = []
    for path in paths:
        t0 = time.perf_counter()
        conn.request("GET", path, headers=headers)
        res = conn.getresponse()
        body = res.read()
        out.append((time.perf_counter() - t0) * 1000)
        if res.status != 200 or not body:
            raise RuntimeError(f"{path}: HTTP {res.status}")
    conn.close()
    return out


def raw_reads(path: Path, keys: list[tuple[int, int, int]]) -> list[float]:
    """Latency (ms) of reading each tile straight from the file."""
    conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    out: list[float] = []
    sql = "SELECT tile_data FROM tiles WHERE zoom_level = ? AND tile_column = ? AND tile_row = ?"
    for z, x, y in keys:
        t0 = time.perf_counter()
        row = conn.execute(sql, (z, x, (1 << z) - 1 - y)).fetchone()
        out.append((time.perf_counter() - t0) * 1000)
        assert row is not None
    conn.close()
    return out


def first_paints(url: str, runs: int) -> list[float]:
    """Login-to-full-map times (ms) in fresh browser contexts."""
    out: list[float] = []
    user, password = OFFICER
    with headless_chromium() as browser:
        for _ in range(runs):
            context = browser.new_context(viewport={"width": 1600, "height": 900})
            page = context.new_page()
            page.goto(url + "/")
            page.fill("#login-user", user)
            page.fill("#login-pass", password)
            start = page.evaluate(
                "() => { document.querySelector('#login-submit').click(); return performance.now(); }"
            )
            done = page.wait_for_function(PAINT_DONE, polling="raf", timeout=30_000).json_value()
            out.append(float(done) - float(start))
            context.close()
    return out


def run(quick: bool) -> dict[str, Any]:
    if not (WEBUI_DIST / "index.html").is_file():
        raise SystemExit("webui/dist is not built: run `make webui`")
    min_bytes = (12 if quick else 100) * 1024 * 1024
    requests = 100 if quick else 1000
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        folder = work / "basemaps"
        folder.mkdir()
        keys = make_mbtiles(folder / f"{LAYER}.mbtiles", min_bytes)
        size_mb = (folder / f"{LAYER}.mbtiles").stat().st_size / 1024 / 1024
        world_orthophoto(folder, 7)
        with (
            servers(work) as (mqtt_url, mongo_uri, _server),
            served_backend(mqtt_url, mongo_uri, **FAST, basemap_dirs=[folder]) as backend,
        ):
            token = backend.token(*OFFICER)
            port = backend.http.port
            rnd = random.Random(1)
            sample = [rnd.choice(keys) for _ in range(requests)]
            paths = [f"/api/v1/basemaps/{LAYER}/{z}/{x}/{y}" for z, x, y in sample]
            timed_gets(port, paths[:20], token)  # warm the connection and the token cache
            tile_ms = timed_gets(port, paths, token)
            health_ms = timed_gets(port, ["/health"] * requests, token)
            raw_ms = raw_reads(folder / f"{LAYER}.mbtiles", sample)
            backend.publish(topics.asset_status(ASSET), online(ASSET))
            backend.publish(topics.telemetry(ASSET), over_the_world(ASSET))
            paints = first_paints(backend.url, 2 if quick else 5)
    p95 = percentile(tile_ms, 0.95)
    return {
        "quick": quick,
        "mbtiles_mb": round(size_mb, 1),
        "tiles_in_file": len(keys),
        "requests": requests,
        "tile_p50_ms": round(percentile(tile_ms, 0.5), 2),
        "tile_p95_ms": round(p95, 2),
        "raw_sqlite_p95_ms": round(percentile(raw_ms, 0.95), 3),
        "http_health_p95_ms": round(percentile(health_ms, 0.95), 2),
        "tile_over_health_p95": round(p95 / percentile(health_ms, 0.95), 2),
        "map_first_paint_ms": round(statistics.median(paints)),
        "map_first_paint_cold_ms": round(paints[0]),
        "paint_runs": len(paints),
        "goal_tile_p95_ms": 20,
        "goal_map_first_paint_ms": 1500,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a 12 MB file, 100 requests, 2 paints (for the suite)")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    print(json.dumps(run(args.quick)))


if __name__ == "__main__":
    main()
