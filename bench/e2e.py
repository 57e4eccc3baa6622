"""Capture-to-browser latency of the workstation: a frame's detections reaching the screen (p50, p95).

Publishes, at 5 frames/s like the simulated UAV's analysis rate, each frame's Detections and its
LocalizedObject fixes with capture_time = now, through a real Mosquitto, the back end (ingest, MongoDB
protocol store, live stream over HTTP) and headless Chromium. An observer the benchmark adds to the page
(tests/e2e/observe.py) watches the DOM, where each marker, list row and overlay box carries its id and
capture time, and stamps each change on the next animation frame; the latency is that stamp minus the
capture time (one machine, one clock). Keys: capture_to_browser_* (the event marker on
the map), capture_to_list_* (its row in the event list), capture_to_box_* (the detection boxes over the
video, drawn as they arrive: no video delay in this run). Back-end batching and stream settings are
the defaults.

Run: .venv/bin/python bench/e2e.py [--frames 100] (needs webui/dist: make webui).
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tests.e2e import messages as m  # noqa: E402
from tests.e2e.harness import CHROMIUM, CHROMIUM_ARGS, PASSWORDS, WEBUI_DIST, start_platform  # noqa: E402
from tests.e2e.observe import RENDER_OBSERVER, renders  # noqa: E402
from tests.fixtures.mongo import start_nx  # noqa: E402
from tests.fixtures.mosquitto import start_dev_broker  # noqa: E402
from tests.polling import wait_until  # noqa: E402

logger = logging.getLogger(__name__)

ASSET, CAMERA = "uav1", "eo"
FPS = 5.0
OBJECTS = 3
SPACING_DEG = 0.003
"""Objects 330 m apart: far enough at the workstation's first zoom that none is hidden in a cluster."""


def percentile(values: list[float], q: float) -> float:
    """The q-quantile (0..1) by linear interpolation."""
    ordered = sorted(values)
    if not ordered:
        return float("nan")
    pos = (len(ordered) - 1) * q
    lo = int(pos)
    hi = min(lo + 1, len(ordered) - 1)
    return ordered[lo] + (ordered[hi] - ordered[lo]) * (pos - lo)


def latencies(records: list[dict[str, Any]], sent: dict[tuple[str, int], float], kind: str) -> list[float]:
    """First render of each sent (id, capture ms) of ``kind``, minus its capture time (ms)."""
    first: dict[tuple[str, int], float] = {}
    for r in records:
        key = (str(r["id"]), round(r["capture_ms"]))
        if r["kind"] == kind and key in sent and key not in first:
            first[key] = float(r["at_ms"])
    return [first[k] - sent[k] for k in first]


def summary(values: list[float]) -> dict[str, float]:
    return {"p50": round(percentile(values, 0.5), 1), "p95": round(percentile(values, 0.95), 1)}


def run(frames: int) -> dict[str, Any]:
    from playwright.sync_api import sync_playwright

    if not (WEBUI_DIST / "index.html").is_file():
        raise SystemExit("webui/dist is not built: run `make webui`")
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "broker").mkdir()
        (Path(tmp) / "nx").mkdir()
        broker = start_dev_broker(Path(tmp) / "broker")
        uri, nx = start_nx(Path(tmp) / "nx")
        platform = start_platform(broker.host, broker.port, uri, video=None, tuning={})
        try:
            platform.publish(m.status(ASSET, CAMERA, None), retain=True)
            platform.publish(m.telemetry(ASSET))
            with sync_playwright() as pw:
                browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
                page = browser.new_page(viewport={"width": 1600, "height": 900})
                page.add_init_script("localStorage.setItem('inus.settings', JSON.stringify({videoDelayMs: 0}))")
                page.add_init_script(RENDER_OBSERVER)
                page.goto(platform.url + "/")
                page.fill("#login-user", "officer")
                page.fill("#login-pass", PASSWORDS["officer"])
                page.click("#login-submit")
                page.wait_for_selector("body.ready", timeout=10_000)
                page.wait_for_selector(f"#asset-list [data-asset='{ASSET}']", timeout=5000)
                page.select_option("#camera-select", f"{ASSET}/{CAMERA}")
                fixes: dict[tuple[str, int], float] = {}
                boxes: dict[tuple[str, int], float] = {}
                start = time.monotonic()
                for seq in range(frames):
                    time.sleep(max(0.0, start + seq / FPS - time.monotonic()))
                    now = datetime.now(UTC)
                    now = now.replace(microsecond=now.microsecond // 1000 * 1000)  # what Date.parse keeps
                    capture_ms = round(now.timestamp() * 1000)
                    platform.publish(m.detections(ASSET, CAMERA, seq, capture_time=now))
                    boxes[("det:e2e", capture_ms)] = now.timestamp() * 1000
                    for k in range(OBJECTS):
                        oid = f"bench-{k}"
                        lat = m.HOME[0] + SPACING_DEG * k + 0.00001 * seq
                        platform.publish(m.fix(ASSET, CAMERA, oid, lat, m.HOME[1], seq=seq, capture_time=now))
                        fixes[(oid, capture_ms)] = now.timestamp() * 1000
                wait_until(lambda: len(renders(page)) >= len(fixes) + len(boxes), timeout=5.0)
                time.sleep(0.5)
                records = renders(page)
                heap = page.evaluate("performance.memory ? performance.memory.usedJSHeapSize : null")
                browser.close()
        finally:
            platform.stop()
            nx.stop()
            broker.server.stop()
    marker = latencies(records, fixes, "marker")
    listed = latencies(records, fixes, "list")
    drawn = latencies(records, boxes, "box")
    return {
        "frames": frames,
        "fps": FPS,
        "fixes_sent": len(fixes),
        "markers_seen": len(marker),
        "rows_seen": len(listed),
        "box_frames_seen": len(drawn),
        "capture_to_browser_p50_ms": summary(marker)["p50"],
        "capture_to_browser_p95_ms": summary(marker)["p95"],
        "capture_to_list_p50_ms": summary(listed)["p50"],
        "capture_to_list_p95_ms": summary(listed)["p95"],
        "capture_to_box_p50_ms": summary(drawn)["p50"],
        "capture_to_box_p95_ms": summary(drawn)["p95"],
        "capture_to_browser_mean_ms": round(statistics.fmean(marker), 1) if marker else None,
        "js_heap_bytes": heap,
        "goal_p95_ms": 300,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100, help="frames to publish at 5 frames/s")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    print(json.dumps(run(args.frames)))


if __name__ == "__main__":
    main()
