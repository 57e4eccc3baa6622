"""Capture to browser on the stack ``make demo`` starts: fixes on the map, boxes over the video, the first frame.

Starts ``python -m services.stack`` with the demo's defaults (only ports and the run folder differ), logs in to the
workstation in headless Chromium with the login the back end prints, as the officer would, and picks the first
camera in the ``#camera-select`` menu (after choosing none, so the video starts from nothing even where the
workstation already shows a camera). An observer the benchmark adds to the page watches the DOM, where each
marker glyph, event-list row and box the video overlay lists carries its object id and the capture time of what
it shows, and stamps each change on the next animation frame; a ``requestVideoFrameCallback`` on the video
element stamps each presented frame.

The window opens once the video plays and the first fix is in the list, and stays open ``--seconds``; fixes
captured in it count, however late they are drawn (the page is watched until it has drawn nothing new for 2 s).

- ``capture_to_browser_p50_ms`` / ``_p95_ms``: a fix's first showing in the event list (its row's ``<time>``
  says its capture time) minus its capture time (the simulated camera's frame time; one machine, one clock), over
  the fixes captured in the measurement window: the whole chain of the demo (camera, ingest, detection, tracking,
  localization, back end, live stream, workstation).
- ``capture_to_map_p50_ms`` / ``_p95_ms``: the same for the fix's marker on the map, where it is drawn on its own
  (a marker inside a cluster or off screen has no glyph in the page; ``map_fixes_rendered`` says how many were).
- ``capture_to_box_p50_ms`` / ``_p95_ms``: the same for the boxes drawn over the video (held back to match the
  video's own delay, so they include it).
- ``video_first_frame_ms``: from the camera's selection (the menu's change event) to the first frame the video
  element presents; ``video_frames`` counts the frames presented in the window.
- ``fixes_stored`` (from the REST API, captured in the window) beside ``fixes_rendered`` (distinct fixes whose
  row was drawn): the list shows each object's newest fix, so it may skip some; none is counted twice.

Run: .venv/bin/python bench/e2e.py [--seconds 60] [--quick] (needs webui/dist: make webui; /usr/bin/chromium).
Goals: p95 under 300 ms, first frame under 2 s.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tempfile
import time
import urllib.parse
import urllib.request
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from bench.support.browser import headless_chromium, require_chromium  # noqa: E402
from bench.support.polling import wait_until  # noqa: E402
from bench.support.renders import RENDER_OBSERVER  # noqa: E402
from bench.support.stack import RunningStack, demo_stack  # noqa: E402

logger = logging.getLogger("bench.e2e")

KEYS = (
    "camera",
    "seconds",
    "capture_to_browser_p50_ms",
    "capture_to_browser_p95_ms",
    "capture_to_map_p50_ms",
    "capture_to_map_p95_ms",
    "capture_to_box_p50_ms",
    "capture_to_box_p95_ms",
    "video_first_frame_ms",
    "video_frames",
    "fixes_stored",
    "fixes_rendered",
    "map_fixes_rendered",
    "box_frames_rendered",
    "stack_ready_s",
    "goal_p95_ms",
    "goal_first_frame_ms",
    "quick",
)
"""The keys of the JSON object this bench prints."""
WEBUI_DIST = ROOT / "webui" / "dist"
FIRST_FRAME_TIMEOUT_S = 30.0
FIRST_FIX_TIMEOUT_S = 120.0
SETTLE_S, SETTLE_MAX_S = 2.0, 30.0
"""After the window, wait until nothing new was drawn for SETTLE_S (at most SETTLE_MAX_S): late fixes count."""
HAS_ROWS = "window.__renders.some((r) => r.kind === 'list')"
VIDEO_OBSERVER = r"""
(() => {
  const bench = { selectedAt: null, firstFrameAt: null, frames: 0 };
  window.__bench = bench;
  document.addEventListener("change", (e) => {
    if (e.target.id !== "camera-select" || !e.target.value) return;
    const video = document.querySelector("video.video");
    bench.selectedAt = performance.now();
    bench.firstFrameAt = null;
    bench.frames = 0;
    const onFrame = (now) => {
      if (bench.firstFrameAt === null) bench.firstFrameAt = now;
      bench.frames += 1;
      video.requestVideoFrameCallback(onFrame);
    };
    video.requestVideoFrameCallback(onFrame);
  }, true);
})();
"""
"""Stamps the camera's selection and each frame the video element presents into ``window.__bench``."""


def percentile(values: list[float], q: float) -> float | None:
    """The q-quantile (0..1) by linear interpolation; None without values."""
    ordered = sorted(values)
    if not ordered:
        return None
    pos = (len(ordered) - 1) * q
    lo = int(pos)
    hi = min(lo + 1, len(ordered) - 1)
    return round(ordered[lo] + (ordered[hi] - ordered[lo]) * (pos - lo), 1)


def first_renders(records: list[dict[str, Any]], kind: str, since_ms: float, until_ms: float) -> dict[Any, float]:
    """Latency (ms) of the first render of each (id, capture time) of ``kind`` captured in the window."""
    first: dict[Any, float] = {}
    for r in records:
        key = (str(r["id"]), r["capture_ms"])
        if r["kind"] == kind and since_ms <= r["capture_ms"] < until_ms and key not in first:
            first[key] = float(r["at_ms"]) - float(r["capture_ms"])
    return first


def stored_fixes(stack: RunningStack, token: str, start: datetime, end: datetime) -> int:
    """Fixes the back end stored with a capture time in [start, end), counted through the REST API."""
    query = {"start": start.isoformat(), "end": end.isoformat(), "limit": "1000"}
    count, cursor = 0, None
    while True:
        params = urllib.parse.urlencode(query | ({"cursor": cursor} if cursor else {}))
        request = urllib.request.Request(
            f"{stack.url}/api/v1/events?{params}", headers={"Authorization": f"Bearer {token}"}
        )
        with urllib.request.urlopen(request, timeout=30) as res:
            page = json.loads(res.read())
        count += len(page["items"])
        cursor = page.get("next_cursor")
        if not cursor:
            return count


def stages(stack: RunningStack, token: str) -> str:
    """Each service's status as the back end last heard it (processed, dropped, lag), one JSON line each."""
    request = urllib.request.Request(
        f"{stack.url}/api/v1/services/status", headers={"Authorization": f"Bearer {token}"}
    )
    try:
        with urllib.request.urlopen(request, timeout=30) as res:
            items = json.loads(res.read()).get("items", [])
    except (OSError, ValueError) as exc:
        return f"(no service status: {exc})"
    return "\n".join(json.dumps(item) for item in items)


def settle(page: Any) -> None:
    """Wait until the page has drawn nothing new for ``SETTLE_S`` (at most ``SETTLE_MAX_S``)."""
    deadline = time.monotonic() + SETTLE_MAX_S
    count = page.evaluate("window.__renders.length")
    while time.monotonic() < deadline:
        time.sleep(SETTLE_S)
        now = page.evaluate("window.__renders.length")
        if now == count:
            return
        count = now


def login(page: Any, stack: RunningStack) -> str:
    """Log in through the workstation's form; returns the session token the page holds."""
    page.goto(stack.url + "/")
    page.fill("#login-user", stack.username)
    page.fill("#login-pass", stack.password)
    with page.expect_response(lambda r: r.url.endswith("/api/v1/auth/login")) as response:
        page.click("#login-submit")
    page.wait_for_selector("body.ready", timeout=30_000)
    token: str = response.value.json()["token"]
    return token


def first_camera(page: Any, timeout_s: float) -> str:
    """The first camera the menu offers, once the assets said they have one."""
    found = wait_until(
        lambda: page.evaluate("[...document.querySelectorAll('#camera-select option')].map(o => o.value)[1] || ''"),
        timeout=timeout_s,
        step=0.25,
    )
    if not found:
        raise RuntimeError(f"no camera in the menu after {timeout_s:g} s")
    return str(found)


def run(seconds: float) -> dict[str, Any]:
    """Boot the stack, watch the workstation for ``seconds`` after the first frame; the JSON figures."""
    if not (WEBUI_DIST / "index.html").is_file():
        raise SystemExit("webui/dist is not built: run `make webui`")
    require_chromium()
    booted = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="inus-bench-e2e-") as tmp, demo_stack(Path(tmp)) as stack:
        ready_s = time.monotonic() - booted
        with headless_chromium() as browser:
            page = browser.new_page(viewport={"width": 1600, "height": 900})
            page.add_init_script(RENDER_OBSERVER)
            page.add_init_script(VIDEO_OBSERVER)
            token = login(page, stack)
            camera = first_camera(page, 120.0)
            page.select_option("#camera-select", "")
            time.sleep(1.0)  # the shown camera, if any, stops
            page.select_option("#camera-select", camera)
            if not wait_until(lambda: page.evaluate("window.__bench.firstFrameAt"), FIRST_FRAME_TIMEOUT_S, 0.05):
                raise RuntimeError(
                    f"{camera}: no video frame {FIRST_FRAME_TIMEOUT_S:g} s after selecting it; the stack said:\n"
                    + stack.tail(60)
                )
            if not wait_until(lambda: page.evaluate(HAS_ROWS), FIRST_FIX_TIMEOUT_S, 0.25):
                raise RuntimeError(
                    f"no fix in the event list {FIRST_FIX_TIMEOUT_S:g} s after the first frame; the stages said:\n"
                    + stages(stack, token)
                    + "\nthe stack said:\n"
                    + stack.tail(60)
                )
            start = datetime.now(UTC)
            time.sleep(seconds)
            end = datetime.now(UTC)
            settle(page)
            bench = page.evaluate("window.__bench")
            rendered = page.evaluate("window.__renders")
        stored = stored_fixes(stack, token, start, end)
    since, until = start.timestamp() * 1000, end.timestamp() * 1000
    rows = list(first_renders(rendered, "list", since, until).values())
    markers = list(first_renders(rendered, "marker", since, until).values())
    boxes = list(first_renders(rendered, "box", since, until).values())
    return {
        "camera": camera,
        "seconds": seconds,
        "capture_to_browser_p50_ms": percentile(rows, 0.5),
        "capture_to_browser_p95_ms": percentile(rows, 0.95),
        "capture_to_map_p50_ms": percentile(markers, 0.5),
        "capture_to_map_p95_ms": percentile(markers, 0.95),
        "capture_to_box_p50_ms": percentile(boxes, 0.5),
        "capture_to_box_p95_ms": percentile(boxes, 0.95),
        "video_first_frame_ms": round(bench["firstFrameAt"] - bench["selectedAt"], 1),
        "video_frames": bench["frames"],
        "fixes_stored": stored,
        "fixes_rendered": len(rows),
        "map_fixes_rendered": len(markers),
        "box_frames_rendered": len(boxes),
        "stack_ready_s": round(ready_s, 1),
        "goal_p95_ms": 300,
        "goal_first_frame_ms": 2000,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python bench/e2e.py", description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="measurement window after the first frame")
    parser.add_argument("--quick", action="store_true", help="a 5 s window (for the test suite)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    result = run(5.0 if args.quick else args.seconds)
    print(json.dumps({**result, "quick": args.quick}))


if __name__ == "__main__":
    main()
