"""Live video on the shipped stack in Chromium, through the back end's one origin (its WHEP proxy).

- a fresh workstation plays the first camera's video before the officer picks one;
- every camera of the demo plays when selected (the video's time advances, a frame grabbed from it is not
  black) and the detector's boxes are drawn over it within 10 s;
- a box drawn on the video starts a track: its id is drawn on the video and its object stands on the map.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest

from bench.support.polling import wait_until
from tests.acceptance.shipped import Stack
from tests.e2e.observe import marker_centre, overlay_items, video_state

pytestmark = [pytest.mark.slow, pytest.mark.browser, pytest.mark.timeout(600)]

BOXES_WITHIN_S = 10.0
GRAB = """() => {
  const v = document.querySelector("video.video");
  if (!v.videoWidth) return null;
  const c = document.createElement("canvas");
  c.width = 160;
  c.height = 90;
  const g = c.getContext("2d");
  g.drawImage(v, 0, 0, c.width, c.height);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let sum = 0, squares = 0;
  for (let i = 0; i < d.length; i += 4) {
    const y = 0.299 * d[i] + 0.587 * d[i + 1] + 0.114 * d[i + 2];
    sum += y;
    squares += y * y;
  }
  const n = d.length / 4, mean = sum / n;
  return { mean, std: Math.sqrt(Math.max(0, squares / n - mean * mean)) };
}"""
"""Mean and spread of the luma of the frame on screen, drawn from the video element into a canvas."""


def cameras(page: Any) -> list[str]:
    """The camera menu's cameras (``asset/camera``), in its order."""
    values: list[str] = page.eval_on_selector_all("#camera-select option", "os => os.map((o) => o.value)")
    return [v for v in values if v]


def assert_plays(page: Any, what: str) -> None:
    """The video shows ``what`` (the caption), its time advances, and its frame is neither black nor flat."""
    started = wait_until(
        lambda: (v := video_state(page))["time"] > 0 and v["width"] > 0 and page.inner_text(".video-caption") == what,
        timeout=30,
        step=0.2,
    )
    assert started, (what, video_state(page), page.inner_text(".video-caption"))
    before = video_state(page)
    advanced = wait_until(lambda: video_state(page)["time"] >= before["time"] + 0.5, timeout=5, step=0.1)
    assert advanced, (before, video_state(page))
    # new frames keep coming (the player may pause it a moment to hold the video for late boxes); H.264 from the
    # simulator is relayed as it is, at the rate it renders, which a saturated machine slows to a few a second
    decoding = wait_until(lambda: video_state(page)["frames"] >= before["frames"] + 3, timeout=15, step=0.1)
    assert decoding, (before, video_state(page))
    frame = page.evaluate(GRAB)
    assert frame is not None and frame["mean"] > 12 and frame["std"] > 3, (what, frame)


def boxes(page: Any, prefix: str) -> list[dict[str, str]]:
    """What the overlay draws under keys starting with ``prefix``, where it has text (a box with its label)."""
    return [i for i in overlay_items(page) if i["id"].startswith(prefix) and i["text"].strip()]


def inside_map(page: Any, point: tuple[float, float]) -> bool:
    """Whether a page point lies on the map."""
    box = page.locator("#map").bounding_box()
    return (
        bool(box)
        and box["x"] <= point[0] <= box["x"] + box["width"]
        and box["y"] <= point[1] <= box["y"] + box["height"]
    )


def seen_by(stack: Stack, camera: str) -> bool:
    """Whether the pipeline has localized anything this camera saw (it is detecting)."""
    asset, name = camera.split("/")
    return bool(stack.api(f"/api/v1/events?asset={asset}&camera={name}&limit=1")["items"])


def test_a_fresh_workstation_plays_the_first_camera_without_a_click(stack: Stack, page: Any, shots: Path) -> None:
    listed = wait_until(lambda: cameras(page), timeout=30)
    assert listed, "the camera menu stayed empty"
    assert wait_until(lambda: page.input_value("#camera-select") == listed[0], timeout=10), page.input_value(
        "#camera-select"
    )
    assert_plays(page, listed[0])
    page.screenshot(path=str(shots / "video-first-camera.png"))


def test_every_camera_plays_and_its_boxes_are_drawn_within_10_s(stack: Stack, page: Any, shots: Path) -> None:
    listed = cameras(page)
    assert len(listed) >= 2, listed  # the UAV's RGB camera and the mast's thermal camera
    for camera in listed:
        # readiness: the pipeline is detecting on this camera (a loaded machine starts it slowly)
        assert wait_until(lambda c=camera: seen_by(stack, c), timeout=240, step=2.0), f"{camera}: nothing detected"
        page.select_option("#camera-select", camera)
        selected = time.monotonic()
        drawn = wait_until(lambda: boxes(page, "det:"), timeout=BOXES_WITHIN_S, step=0.1)
        assert drawn, (camera, overlay_items(page))
        assert time.monotonic() - selected <= BOXES_WITHIN_S + 0.5
        assert_plays(page, camera)
        page.screenshot(path=str(shots / f"video-{camera.replace('/', '-')}.png"))


def test_a_box_drawn_on_the_video_is_tracked_on_the_video_and_on_the_map(stack: Stack, page: Any, shots: Path) -> None:
    camera = "uav1/rgb"
    page.select_option("#camera-select", camera)
    assert_plays(page, camera)
    before = {i["id"] for i in overlay_items(page) if i["id"].startswith("track:")}
    canvas = page.locator("canvas.overlay").bounding_box()
    assert canvas is not None
    x0, y0 = canvas["x"] + canvas["width"] * 0.42, canvas["y"] + canvas["height"] * 0.42
    x1, y1 = canvas["x"] + canvas["width"] * 0.58, canvas["y"] + canvas["height"] * 0.58
    page.mouse.move(x0, y0)
    page.mouse.down()
    page.mouse.move((x0 + x1) / 2, (y0 + y1) / 2, steps=4)
    page.mouse.move(x1, y1, steps=4)
    page.mouse.up()
    tracked = wait_until(lambda: [i for i in boxes(page, "track:") if i["id"] not in before], timeout=30, step=0.2)
    assert tracked, overlay_items(page)
    track_id = tracked[0]["id"].removeprefix("track:")
    assert f"track {track_id}" in tracked[0]["text"], tracked[0]
    page.screenshot(path=str(shots / "video-track.png"))
    # the track's fixes: its object in the event list, and its marker on the map where the list focuses it
    row = f"#event-list li[data-id='{track_id}']"
    page.wait_for_selector(row, timeout=60_000)
    page.click(row)
    on_map = wait_until(lambda: (c := marker_centre(page, track_id)) is not None and inside_map(page, c), timeout=10)
    assert on_map, (marker_centre(page, track_id), page.locator("#map").bounding_box())
    page.screenshot(path=str(shots / "map-track.png"))
