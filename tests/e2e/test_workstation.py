"""The workstation in headless Chromium against the running platform: map, lists, video, commands, roles."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import pytest

from bench.support.polling import wait_until
from shared.contracts import topics
from shared.contracts.assets import Availability, ServiceStatus
from shared.contracts.base import new_id, utc_now
from shared.contracts.common import BBox
from shared.contracts.topics import CommandKind
from tests.e2e import messages as m
from tests.e2e.conftest import ASSET, CAMERA, OFFLINE_ASSET, Session
from tests.e2e.harness import Platform
from tests.e2e.observe import map_centre, marker_centre, overlay_items, renders, video_state

pytestmark = pytest.mark.browser


def distance(p: tuple[float, float], q: tuple[float, float]) -> float:
    return math.hypot(p[0] - q[0], p[1] - q[1])


def status_classes(page: Any, key: str) -> str:
    return str(page.evaluate("(k) => document.querySelector(`[data-key='${k}']`)?.className || ''", key))


def test_page_loads_without_console_errors(platform: Platform, officer: Session, artifacts: Path) -> None:
    page = officer.page
    # the module's first page waits for the platform and the login too: a loaded machine takes longer
    page.wait_for_selector(f"#asset-list [data-asset='{ASSET}'].asset-online", timeout=15_000)
    assert "status-ok" in status_classes(page, "backend")
    assert "status-ok" in status_classes(page, f"asset:{ASSET}")
    assert page.locator("#user").inner_text() == "officer (officer)"
    assert officer.errors == []


def test_event_shows_in_list_and_on_map_within_2s(platform: Platform, page: Any) -> None:
    lat, lon = m.HOME[0] + 0.0031, m.HOME[1] - 0.0024
    sent = time.time()
    platform.publish(m.fix(ASSET, CAMERA, "walker-1", lat, lon))
    page.wait_for_selector("#event-list li[data-id='walker-1']", timeout=2000)
    listed = time.time() - sent
    markers = wait_until(lambda: renders(page, "marker", "walker-1"), timeout=2.0)
    assert markers, "no marker rendered"
    assert markers[0]["at_ms"] / 1000 - sent < 2.0
    assert listed < 2.0
    rows = wait_until(lambda: renders(page, "list", "walker-1"), timeout=2.0)
    assert rows and rows[0]["at_ms"] / 1000 - sent < 2.0
    assert page.locator("#event-list li[data-id='walker-1'] .ev-title").inner_text() == "person 87%"


def test_clicking_an_event_centres_the_map_on_it(platform: Platform, page: Any, artifacts: Path) -> None:
    lat, lon = m.HOME[0] - 0.0042, m.HOME[1] + 0.0057
    platform.publish(m.fix(ASSET, CAMERA, "car-7", lat, lon, label=m.ObjectClass.VEHICLE, speed=8.4, heading=72.0))
    page.wait_for_selector("#event-list li[data-id='car-7']", timeout=2000)
    before = marker_centre(page, "car-7")
    assert before is None or distance(before, map_centre(page)) > 20.0  # not yet in the middle
    page.click("#event-list li[data-id='car-7']")
    # the map centres on the object: its marker sits in the middle of the map (to the rounded pixel)
    centred = wait_until(
        lambda: (c := marker_centre(page, "car-7")) is not None and distance(c, map_centre(page)) <= 1.0, timeout=2.0
    )
    assert centred, (marker_centre(page, "car-7"), map_centre(page))
    assert "selected" in (page.get_attribute("#event-list li[data-id='car-7']", "class") or "")
    page.screenshot(path=str(artifacts / "focus-event.png"))


def test_video_plays_frames_from_whep(platform: Platform, page: Any) -> None:
    page.select_option("#camera-select", f"{ASSET}/{CAMERA}")
    playing = wait_until(
        lambda: (v := video_state(page))["time"] > 0 and v["frames"] >= 10 and v["width"] == 640, timeout=15.0
    )
    assert playing, video_state(page)
    assert "status-ok" in status_classes(page, "video")


def test_drawing_a_box_starts_tracking_and_the_track_is_drawn(platform: Platform, page: Any, artifacts: Path) -> None:
    page.select_option("#camera-select", f"{ASSET}/{CAMERA}")
    listener = platform.probe("e2e-tracking")
    command_topic = topics.command(ASSET, CAMERA, CommandKind.TRACK_START)
    assert listener.subscribe(command_topic) < 0x80
    canvas = page.locator("canvas.overlay").bounding_box()
    assert canvas is not None
    # the 640x360 video fills the 16:9 canvas; boxes are in the camera's 1280x720 image
    x0, y0 = canvas["x"] + canvas["width"] * 0.25, canvas["y"] + canvas["height"] * 0.25
    x1, y1 = canvas["x"] + canvas["width"] * 0.50, canvas["y"] + canvas["height"] * 0.60
    page.mouse.move(x0, y0)
    page.mouse.down()
    page.mouse.move((x0 + x1) / 2, (y0 + y1) / 2, steps=4)
    page.mouse.move(x1, y1, steps=4)
    page.mouse.up()
    received = listener.until(command_topic, timeout_s=5.0)[-1]
    command = json.loads(received.payload)
    assert command["kind"] == "track_start"
    assert command["issued_by"] == "officer"
    assert command["tracker"] == "CSRT"
    box = command["box"]
    assert [box["x1"], box["y1"], box["x2"], box["y2"]] == pytest.approx(
        [0.25 * m.FRAME_W, 0.25 * m.FRAME_H, 0.50 * m.FRAME_W, 0.60 * m.FRAME_H], abs=4.0
    )
    for seq in range(12):
        shift = 6.0 * seq
        tracked = BBox(x1=box["x1"] + shift, y1=box["y1"], x2=box["x2"] + shift, y2=box["y2"])
        platform.publish(m.track(ASSET, CAMERA, "t-1", seq, tracked, command_id=command["id"]))
        time.sleep(0.08)
    drawn = wait_until(lambda: renders(page, "box", "track:t-1"), timeout=6.0)
    assert drawn, overlay_items(page)
    assert any(i["id"] == "track:t-1" and "track t-1" in i["text"] for i in overlay_items(page))
    page.wait_for_selector("[data-key='track:t-1'].status-ok", timeout=2000)
    page.screenshot(path=str(artifacts / "tracking.png"))


def test_zoom_menu_and_point_mode_send_commands(platform: Platform, page: Any, artifacts: Path) -> None:
    page.select_option("#camera-select", f"{ASSET}/{CAMERA}")
    listener = platform.probe("e2e-ingest")
    zoom_topic = topics.command(ASSET, CAMERA, CommandKind.ZOOM)
    point_topic = topics.command(ASSET, CAMERA, CommandKind.POINT)
    assert listener.subscribe(topics.Filters.COMMANDS) < 0x80
    page.select_option("#zoom-select", "4")
    zoom = json.loads(listener.until(zoom_topic, timeout_s=5.0)[-1].payload)
    assert zoom["zoom"] == 4.0
    # two objects about 110 m apart; the officer clicks the map halfway between their markers
    a, b = (m.HOME[0] + 0.0100, m.HOME[1] + 0.0100), (m.HOME[0] + 0.0105, m.HOME[1] + 0.0112)
    platform.publish(m.fix(ASSET, CAMERA, "point-a", *a))
    platform.publish(m.fix(ASSET, CAMERA, "point-b", *b))
    page.click("#event-list li[data-id='point-a']", timeout=5000)

    def settled() -> tuple[tuple[float, float], tuple[float, float]] | None:
        """Both markers, once the cluster layer's animation to the new zoom has ended (two equal readings)."""
        first = (marker_centre(page, "point-a"), marker_centre(page, "point-b"))
        time.sleep(0.1)
        again = (marker_centre(page, "point-a"), marker_centre(page, "point-b"))
        return again if again[0] and again[1] and first == again else None  # type: ignore[return-value]

    ends = wait_until(settled, timeout=3.0)
    assert ends, "both markers on the map"
    (xa, ya), (xb, yb) = ends
    assert distance((xa, ya), (xb, yb)) > 60.0
    page.keyboard.press("p")
    assert page.get_attribute("#point-mode", "aria-pressed") == "true"
    page.mouse.click((xa + xb) / 2, (ya + yb) / 2)
    point = json.loads(listener.until(point_topic, timeout_s=5.0)[-1].payload)
    # markers sit on whole pixels: halfway is within half a pixel (< 0.5 m at the focus zoom, 17)
    expected = [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2]
    assert [point["location"]["lat"], point["location"]["lon"]] == pytest.approx(expected, abs=1e-5)
    assert point["pixel"] is None
    assert page.get_attribute("#point-mode", "aria-pressed") == "false"
    page.keyboard.press("?")
    assert page.evaluate("document.getElementById('help').open")
    page.screenshot(path=str(artifacts / "help.png"))
    page.keyboard.press("Escape")
    assert not page.evaluate("document.getElementById('help').open")


def test_asset_going_offline_turns_red_and_pulses(platform: Platform, page: Any, artifacts: Path) -> None:
    asset = OFFLINE_ASSET
    will = m.status(asset, "thermal", None, state=Availability.OFFLINE)
    link = platform.probe("e2e-cam2", will=(topics.asset_status(asset), will.to_json()))
    link.publish(topics.asset_status(asset), m.status(asset, "thermal", None).to_json(), retain=True)
    link.publish(topics.telemetry(asset), m.telemetry(asset).to_json())
    page.wait_for_selector(f"[data-key='asset:{asset}'].status-ok", timeout=5000)
    sock = link.client.socket()
    assert sock is not None
    sock.close()  # the connection dies without DISCONNECT: the broker sends the last will
    page.wait_for_selector(f"[data-key='asset:{asset}'].status-alert", timeout=10_000)
    animation = page.evaluate(
        "(k) => getComputedStyle(document.querySelector(`[data-key='${k}']`)).animationName", f"asset:{asset}"
    )
    assert animation == "pulse"
    assert page.locator(f"#asset-list [data-asset='{asset}'] .asset-state").inner_text().lower() == "offline"
    page.screenshot(path=str(artifacts / "asset-offline.png"))


def test_viewer_sees_everything_but_cannot_command(
    platform: Platform, browser: Any, officer: Session, artifacts: Path
) -> None:
    platform.publish(m.fix(ASSET, CAMERA, "seen-by-viewer", m.HOME[0], m.HOME[1] + 0.001))
    viewer = Session(browser, platform, "viewer")
    try:
        page = viewer.page
        page.wait_for_selector("#event-list li[data-id='seen-by-viewer']", timeout=5000)
        for selector in ("#zoom-select", "#tracker-select", "#point-mode", "#stop-track"):
            assert page.is_disabled(selector), selector
        assert "readonly" in (page.get_attribute(".player", "class") or "")
        listener = platform.probe("e2e-viewer-commands")
        assert listener.subscribe(topics.Filters.COMMANDS) < 0x80
        page.select_option("#camera-select", f"{ASSET}/{CAMERA}")
        canvas = page.locator("canvas.overlay").bounding_box()
        assert canvas is not None
        page.mouse.move(canvas["x"] + 50, canvas["y"] + 50)
        page.mouse.down()
        page.mouse.move(canvas["x"] + 200, canvas["y"] + 150, steps=5)
        page.mouse.up()
        with pytest.raises(TimeoutError):
            listener.next_message(timeout_s=1.0)
        client = platform.backend.app.test_client()
        refused = client.post(
            "/api/v1/commands/zoom",
            json={"asset": ASSET, "camera": CAMERA, "zoom": 2.0},
            headers={"Authorization": f"Bearer {platform.token('viewer')}"},
        )
        assert refused.status_code == 403
        assert refused.get_json()["error"]["code"] == "forbidden"
        page.screenshot(path=str(artifacts / "viewer.png"))
        assert viewer.errors == []
        assert officer.errors == []
    finally:
        viewer.close()


def test_stale_drops_turn_the_lag_box_amber(platform: Platform, page: Any) -> None:
    status = ServiceStatus(
        service="localization", instance="e2e", processed=10, dropped_stale=0, lag_s=0.3, budget_s=5.0, interval_s=5.0
    )
    topic = topics.service_status(status.service, status.instance)
    assert platform.publisher.publish(topic, status.to_json()) == 0
    page.wait_for_selector("[data-key='lag'].status-ok", timeout=15_000)  # read every 5 s
    dropping = status.model_copy(update={"id": new_id(), "timestamp": utc_now(), "dropped_stale": 7, "lag_s": 4.2})
    assert platform.publisher.publish(topic, dropping.to_json()) == 0
    page.wait_for_selector("[data-key='lag'].status-warn", timeout=15_000)
    assert page.locator("[data-key='lag']").inner_text() == "Lag 4.2 s, 7 stale dropped"
