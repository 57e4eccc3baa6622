"""The officer's other commands on the shipped stack, in Chromium, and the platform's two outside clients.

- an event clicked in the event list centres the map on it and shows its snapshot;
- a zone drawn with the top menu's "New zone" raises the alert, in the alert panel, when an object enters it;
- a map click in point mode is acknowledged and turns the simulated mast camera to the clicked point;
- a zoom picked in the top menu narrows the camera's reported field of view and its footprint on the map;
- a C2 client with an API token an admin made reads events and tracks over REST and follows the SSE stream;
- an external MQTT consumer with its own broker account reads the public topics and is refused elsewhere.

The mast camera (a fixed asset) is the one commanded: its pose changes only when the officer changes it.
"""

from __future__ import annotations

import json
import math
import re
import secrets
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any

import paho.mqtt.client as mqtt
import pytest
from pyproj import Geod

from bench.support.polling import wait_until
from services.stack.platform import load_platform
from shared.contracts import topics
from shared.contracts.topics import CommandKind, Filters
from tests.acceptance.shipped import Stack
from tests.fixtures.mqtt import NOT_AUTHORIZED, Probe

pytestmark = [pytest.mark.slow, pytest.mark.browser, pytest.mark.timeout(600)]

MAST = "mast1"
CAMERA = "mast1/thermal"
GEOD = Geod(ellps="WGS84")
CONSUMER_LINE = re.compile(r"MQTT consumer: mqtt://([\d.]+):(\d+)  login: (\S+) / (\S+)$")
BUS_LINE = re.compile(r"stack up: MQTT_URL=mqtt://([\d.]+):(\d+) ")
GRANTED_QOS1 = 1
WIDEST = {"asset": MAST, "camera": "thermal", "zoom": 1.0}
"""The mast camera's zoom command to its widest view (what it starts with)."""
POSITION = re.compile(r"^(-?\d+\.\d+), (-?\d+\.\d+)$")
FOOTPRINT = """() => {
  const p = document.querySelector("path.footprint-thermal");
  const icon = document.querySelector(".asset-icon-inner[data-asset='mast1']");
  if (!p || !icon) return null;
  const m = p.getScreenCTM();
  const n = (p.getAttribute("d") || "").match(/-?\\d+(\\.\\d+)?/g) || [];
  const corners = [];
  for (let i = 0; i + 1 < n.length; i += 2) {
    const s = new DOMPoint(Number(n[i]), Number(n[i + 1])).matrixTransform(m);
    corners.push([s.x, s.y]);
  }
  const r = icon.getBoundingClientRect();
  return { mast: [r.left + r.width / 2, r.top + r.height / 2], corners };
}"""
"""The mast camera's footprint on the map (the demo's one thermal camera) and the mast's icon, in page pixels."""


def request(stack: Stack, method: str, path: str, body: Any = None, token: str | None = None) -> tuple[int, Any]:
    """``method path`` with a bearer token (the admin's by default): (status, JSON body or None)."""
    data = json.dumps(body).encode() if body is not None else None
    headers = {"Authorization": f"Bearer {token or stack.token}", "Content-Type": "application/json"}
    req = urllib.request.Request(stack.url + path, data=data, method=method, headers=headers)
    try:
        with urllib.request.urlopen(req, timeout=30) as res:
            raw = res.read()
            return res.status, json.loads(raw) if raw else None
    except urllib.error.HTTPError as err:
        return err.code, None


def telemetry(stack: Stack) -> dict[str, Any]:
    """The mast's newest telemetry, as the back end stores it."""
    return dict(stack.api(f"/api/v1/assets/{MAST}")["telemetry"])


def heading(t: dict[str, Any]) -> float:
    """Where the camera looks (deg from north): the platform's yaw plus a platform-relative gimbal yaw."""
    g = t["gimbal"]
    base = t["platform"]["yaw_deg"] if g["frame"] == "platform" else 0.0
    return float((base + g["yaw_deg"]) % 360)


def angle_gap(a: float, b: float) -> float:
    return abs((a - b + 180) % 360 - 180)


def map_centre(page: Any) -> tuple[float, float]:
    box = page.locator("#map").bounding_box()
    return box["x"] + box["width"] / 2, box["y"] + box["height"] / 2


def position_at(page: Any, x: float, y: float) -> tuple[float, float]:
    """The map's own readout of the position under page pixel (x, y), in decimal degrees."""
    page.select_option("#coordinate-format", "dd")
    page.mouse.move(x, y)
    shown = page.inner_text("#cursor-position").strip()
    m = POSITION.match(shown)
    assert m, shown
    return float(m[1]), float(m[2])


def command_box(page: Any) -> dict[str, str]:
    """The status bar's command box: its text and level."""
    box = page.locator(".status-box[data-key='command']")
    if not box.count():
        return {"text": "", "class": ""}
    return {"text": box.inner_text(), "class": box.get_attribute("class") or ""}


def acknowledged(page: Any, what: str) -> bool:
    """Whether the status bar reports command ``what`` (as the workstation names it) done by the asset."""
    b = command_box(page)
    return b["text"] == f"{what}: done" and "status-ok" in b["class"]


def footprint(page: Any) -> tuple[tuple[float, float], list[tuple[float, float]]] | None:
    """Where the mast is on screen and its camera's footprint's corners (page pixels); None until both are drawn."""
    drawn = page.evaluate(FOOTPRINT)
    if not drawn or not drawn["corners"]:
        return None
    return tuple(drawn["mast"]), [tuple(c) for c in drawn["corners"]]


def spread_deg(page: Any) -> float:
    """The angle (deg) the footprint's corners span seen from the mast on the map (inf: none drawn)."""
    drawn = footprint(page)
    if drawn is None:
        return math.inf
    (x0, y0), corners = drawn
    bearings = sorted(math.degrees(math.atan2(x - x0, y0 - y)) % 360 for x, y in corners)
    gaps = [(b - a) for a, b in zip(bearings, [*bearings[1:], bearings[0] + 360], strict=True)]
    return 360 - max(gaps)


def inside(point: tuple[float, float], ring: list[tuple[float, float]]) -> bool:
    """Whether ``point`` lies in polygon ``ring`` (even-odd rule, any consistent coordinates)."""
    x, y = point
    hit = False
    for (x0, y0), (x1, y1) in zip(ring, [*ring[1:], ring[0]], strict=True):
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            hit = not hit
    return hit


def on_bare_map(page: Any, point: tuple[float, float]) -> bool:
    """Whether a click at page ``point`` reaches the map itself (its tiles or background, not a marker)."""
    return bool(
        page.evaluate(
            "([x, y]) => { const e = document.elementFromPoint(x, y);"
            " return !!e && !!e.closest('#map') && !e.classList.contains('leaflet-interactive')"
            " && !e.closest('.leaflet-marker-pane, .leaflet-popup-pane, .leaflet-control-container'); }",
            list(point),
        )
    )


def show_mast(page: Any) -> tuple[float, float]:
    """Watch the mast camera and centre the map on the mast (the asset list's focus): its page pixel."""
    page.select_option("#camera-select", CAMERA)
    page.wait_for_selector(f"#asset-list [data-asset='{MAST}']", timeout=60_000)
    page.click(f"#asset-list [data-asset='{MAST}'] .asset-name")
    page.keyboard.press("Escape")
    drawn = wait_until(lambda: footprint(page), timeout=10)
    assert drawn, "the mast or its camera's footprint is not on the map"
    return drawn[0]


def test_an_event_clicked_centres_the_map_on_it_and_shows_its_snapshot(stack: Stack, page: Any, shots: Path) -> None:
    def with_snapshot() -> str | None:
        """The newest row whose thumbnail shows a snapshot."""
        return page.evaluate(
            "() => { const li = [...document.querySelectorAll('#event-list li.event')].find((r) => {"
            " const i = r.querySelector('img.thumb'); return !i.hidden && i.complete && i.naturalWidth > 0; });"
            " return li ? li.dataset.id : null; }"
        )

    page.check("#filter-ended")  # an ended object keeps its row (people walk out of view)
    # somewhere else first, so that the click must move the map
    page.fill("#map-search", "38.0, 23.6")
    page.press("#map-search", "Enter")
    page.keyboard.press("Escape")
    ident = wait_until(with_snapshot, timeout=120, step=1.0)
    assert ident, "no event in the list shows a snapshot"
    row = page.locator(f"#event-list li[data-id='{ident}']")
    shown = row.locator(".coords")  # the row's position (the object's newest, as the workstation has it)
    before = (float(shown.get_attribute("data-lat")), float(shown.get_attribute("data-lon")))
    row.locator(".ev-title").click()  # not on the position, which a click copies
    after = (float(shown.get_attribute("data-lat")), float(shown.get_attribute("data-lon")))
    assert "selected" in (row.get_attribute("class") or "")
    assert page.locator(".focus-ring").count() == 1  # ringed for a few seconds
    assert page.locator(".inspect-popup").is_visible()
    centre = position_at(page, *map_centre(page))
    gap_m = min(GEOD.inv(lon, lat, centre[1], centre[0])[2] for lat, lon in (before, after))
    assert gap_m < 8, (centre, before, after)  # a few pixels at this zoom: the map moved from 20 km away
    # and that position is the back end's object: beside one of its fixes (within its error and its motion)
    fixes = stack.api(f"/api/v1/events?object_id={ident}&limit=100")["items"]
    assert fixes, ident
    gaps = [GEOD.inv(f["position"]["lon"], f["position"]["lat"], after[1], after[0])[2] for f in fixes]
    assert min(gaps) < 30, (after, min(gaps))
    # the thumbnail is this event's snapshot, as the back end serves it
    status, jpeg = stack.api(f"/api/v1/events/{ident}/snapshot", raw=True)
    assert status == 200 and jpeg[:2] == b"\xff\xd8", status
    shown = row.locator("img.thumb").evaluate("i => [i.naturalWidth, i.naturalHeight]")
    height, width = jpeg_size(jpeg)
    assert shown == [width, height], (shown, width, height)
    page.screenshot(path=str(shots / "officer-event-focus.png"))


def jpeg_size(data: bytes) -> tuple[int, int]:
    """(height, width) from a JPEG's start-of-frame segment."""
    i = 2
    while i < len(data):
        marker, length = data[i + 1], int.from_bytes(data[i + 2 : i + 4], "big")
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            return int.from_bytes(data[i + 5 : i + 7], "big"), int.from_bytes(data[i + 7 : i + 9], "big")
        i += 2 + length
    raise AssertionError("no start-of-frame in the snapshot")


def test_a_zone_drawn_with_the_menu_alerts_the_officer_when_an_object_enters(
    stack: Stack, page: Any, shots: Path
) -> None:
    # around where the UAV's camera localizes vehicles as it flies its circuit (new objects keep entering)
    seen = wait_until(lambda: stack.api("/api/v1/objects?asset=uav1&limit=1")["items"], timeout=300, step=3.0)
    assert seen, "the UAV's camera localized no object"
    p = seen[0]["position"]
    page.fill("#map-search", f"{p['lat']:.6f}, {p['lon']:.6f}")
    page.press("#map-search", "Enter")
    page.keyboard.press("Escape")
    for _ in range(2):
        page.click(".leaflet-control-zoom-out")
    x, y = map_centre(page)
    before = {z["id"] for z in stack.api("/api/v1/zones")["items"]}
    page.click("#zone-new")
    for dx, dy in ((-250, -250), (250, -250), (250, 250), (-250, 250)):
        page.mouse.click(x + dx, y + dy)
    page.keyboard.press("Enter")
    made = wait_until(lambda: [z for z in stack.api("/api/v1/zones")["items"] if z["id"] not in before], timeout=10)
    assert made, "the drawn zone was not saved"
    zone = made[0]
    try:
        page.wait_for_selector("path.zone", timeout=10_000)  # drawn on the map

        def alert() -> dict[str, Any] | None:
            items = stack.api("/api/v1/alerts?limit=200")["items"]
            return next((a for a in items if a.get("zone_id") == zone["id"] and a["kind"] == "zone_entry"), None)

        raised = wait_until(alert, timeout=180, step=2.0)
        assert raised, "no object entered the drawn zone"
        ring = [(lon, lat) for lon, lat in zone["geometry"]["coordinates"][0]]
        assert inside((raised["position"]["lon"], raised["position"]["lat"]), ring), raised["position"]
        row = page.locator(f"#alert-list li[data-id='{raised['id']}']")
        row.wait_for(timeout=10_000)
        assert f"entered zone {zone['name']}" in row.inner_text(), row.inner_text()
        assert "open" in (row.get_attribute("class") or "")
        page.screenshot(path=str(shots / "officer-zone-alert.png"))
    finally:  # every new object in it would raise one more alert
        assert request(stack, "DELETE", f"/api/v1/zones/{zone['id']}")[0] == 204


def test_a_map_click_in_point_mode_turns_the_mast_camera_there(stack: Stack, page: Any, shots: Path) -> None:
    mast = show_mast(page)
    t0 = telemetry(stack)
    h0 = heading(t0)
    # 25 to 40 degrees to the side of where it looks, 60 to 90 px (110 to 170 m at the focus zoom) from the mast,
    # where the click falls on the map itself (not on an object's marker, which a click would inspect)
    candidates = [
        (mast[0] + r * math.sin(math.radians(h0 + a)), mast[1] - r * math.cos(math.radians(h0 + a)))
        for a in (25, -25, 32, -32, 40, -40)
        for r in (70, 60, 80, 90)
    ]
    target = next((c for c in candidates if on_bare_map(page, c)), None)
    assert target, "no bare map beside the mast camera's view"
    lat, lon = position_at(page, *target)
    page.click("#point-mode")
    assert page.get_attribute("#point-mode", "aria-pressed") == "true"
    page.mouse.click(*target)
    assert wait_until(lambda: acknowledged(page, "Point"), timeout=15), command_box(page)
    assert page.get_attribute("#point-mode", "aria-pressed") == "false"
    p = t0["position"]
    expected, _, _ = GEOD.inv(p["lon"], p["lat"], lon, lat)
    turned = wait_until(lambda: angle_gap(heading(telemetry(stack)), expected) < 1.5, timeout=15, step=0.5)
    assert turned, (h0, heading(telemetry(stack)), expected)
    assert angle_gap(h0, expected) > 20
    # the footprint on the map now covers the clicked point
    covered = wait_until(lambda: (d := footprint(page)) and inside(target, d[1]), timeout=10, step=0.3)
    assert covered, (target, footprint(page))
    page.screenshot(path=str(shots / "officer-point.png"))


def test_a_zoom_picked_narrows_the_field_of_view_and_the_footprint(stack: Stack, page: Any, shots: Path) -> None:
    show_mast(page)
    t0 = telemetry(stack)
    hfov0 = t0["camera"]["hfov_deg"]  # the widest view (ST 0601 reports the field of view, not a zoom factor)
    spread0 = spread_deg(page)
    assert abs(spread0 - hfov0) < 0.35 * hfov0, (spread0, hfov0)  # the footprint spans the camera's view
    page.select_option("#zoom-select", "2")
    assert wait_until(lambda: acknowledged(page, "Zoom"), timeout=15), command_box(page)
    narrower = 2 * math.degrees(math.atan(math.tan(math.radians(hfov0 / 2)) / 2))
    reported = wait_until(lambda: abs(telemetry(stack)["camera"]["hfov_deg"] - narrower) < 0.2, timeout=15, step=0.5)
    assert reported, (hfov0, narrower, telemetry(stack)["camera"])
    shrunk = wait_until(lambda: abs(spread_deg(page) - narrower) < 0.35 * narrower, timeout=10, step=0.3)
    assert shrunk, (spread0, spread_deg(page), hfov0, narrower)
    for _ in range(4):  # and it stays so
        page.wait_for_timeout(300)
        assert abs(spread_deg(page) - narrower) < 0.35 * narrower, (spread_deg(page), narrower)
    page.screenshot(path=str(shots / "officer-zoom.png"))
    # and back: the widest view again
    page.select_option("#zoom-select", "1")
    widened = wait_until(lambda: abs(telemetry(stack)["camera"]["hfov_deg"] - hfov0) < 0.2, timeout=15, step=0.5)
    assert widened, (hfov0, telemetry(stack)["camera"])


def sse_event(stack: Stack, token: str, channels: str) -> dict[str, Any]:
    """The first event of the live stream on ``channels`` (its name, id and JSON data), read with ``token``."""
    req = urllib.request.Request(
        f"{stack.url}/api/v1/stream?channels={channels}",
        headers={"Authorization": f"Bearer {token}", "Accept": "text/event-stream"},
    )
    event: dict[str, Any] = {}
    with urllib.request.urlopen(req, timeout=30) as res:
        assert res.headers["Content-Type"].startswith("text/event-stream"), res.headers["Content-Type"]
        for raw in res:
            line = raw.decode().rstrip("\n")
            if not line:
                if "data" in event:
                    return event
                event = {}
                continue
            key, _, value = line.partition(":")
            if key in ("event", "id"):
                event[key] = value.strip()
            elif key == "data":
                event["data"] = json.loads(value)
    raise AssertionError("the stream ended before an event")


def test_a_c2_client_with_an_api_token_reads_events_and_tracks_and_follows_the_stream(
    stack: Stack, page: Any, shots: Path
) -> None:
    # as an admin makes one: a user for the C2 system (a viewer) and a token acting as it
    user = f"c2-{secrets.token_hex(3)}"
    status, _ = request(
        stack, "POST", "/api/v1/users", {"username": user, "role": "viewer", "password": secrets.token_urlsafe(24)}
    )
    assert status == 201, status
    status, made = request(stack, "POST", "/api/v1/tokens", {"name": "C2 acceptance", "user": user})
    assert status == 201 and made["user"] == user, (status, made)
    token = made["token"]
    status, events = request(stack, "GET", "/api/v1/events?limit=20", token=token)
    assert status == 200 and events["items"], (status, events)
    assert {e["id"] for e in events["items"]} <= {e["id"] for e in stack.api("/api/v1/events?limit=200")["items"]}
    status, tracks = request(stack, "GET", "/api/v1/tracks?limit=20", token=token)
    assert status == 200, status
    ids = {t["track_id"] for t in tracks["items"]}
    assert ids <= {t["track_id"] for t in stack.api("/api/v1/tracks?limit=200")["items"]}
    for ident in sorted(ids)[:3]:
        status, one = request(stack, "GET", f"/api/v1/tracks/{ident}", token=token)
        assert status == 200 and one["track_id"] == ident, (status, one)
    # the token acts as its user: a viewer reads, it does not command
    assert request(stack, "POST", "/api/v1/commands/zoom", WIDEST, token=token)[0] == 403
    assert request(stack, "GET", "/api/v1/events?limit=1", token="not-a-token")[0] == 401
    event = sse_event(stack, token, "localized,detections")
    assert event.get("event") in ("localized", "detections"), event
    assert event["data"]["frame"]["asset"] if event["event"] == "detections" else event["data"]["asset"], event
    # revoked, the token is refused
    assert request(stack, "DELETE", f"/api/v1/tokens/{made['token_id']}")[0] == 204
    assert request(stack, "GET", "/api/v1/events?limit=1", token=token)[0] == 401
    page.screenshot(path=str(shots / "officer-c2.png"))


def printed(stack: Stack, line: re.Pattern[str]) -> re.Match[str]:
    """The first line of the stack's output that matches ``line``."""
    found = next((m for text in list(stack.lines) if (m := line.search(text))), None)
    assert found, f"the stack printed no line like {line.pattern}"
    return found


def received(probe: Probe, seconds: float) -> list[str]:
    """The topics of the live messages ``probe`` gets in the next ``seconds``."""
    seen: list[str] = []
    end = time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0:
        try:
            message = probe.next_message(left)
        except TimeoutError:
            break
        if not message.retain:
            seen.append(message.topic)
    return seen


def test_an_external_mqtt_consumer_reads_the_public_topics_and_is_refused_elsewhere(
    stack: Stack, page: Any, shots: Path
) -> None:
    host, port, user, password = printed(stack, CONSUMER_LINE).groups()
    assert user in load_platform().accounts["readonly"], user  # the account platform.yaml provisions
    probes: list[Probe] = []

    def probe(name: str, bus_port: int, *login: str) -> tuple[Probe, int]:
        p = Probe(name)
        probes.append(p)
        return p, p.connect(host, bus_port, *login).value

    try:
        assert probe("anonymous", int(port))[1] == NOT_AUTHORIZED
        assert probe("wrong", int(port), user, password + "x")[1] == NOT_AUTHORIZED
        consumer, answer = probe("consumer", int(port), user, password)
        assert answer == 0
        # the services' own (anonymous, local) listener carries what the consumer is refused
        services, answer = probe("services", int(printed(stack, BUS_LINE)[2]))
        assert answer == 0
        assert consumer.subscribe(Filters.ALL) == GRANTED_QOS1
        # granted too (Mosquitto checks each delivery against the account's read rules), yet nothing comes
        assert consumer.subscribe(Filters.FRAMES) == GRANTED_QOS1
        assert services.subscribe(Filters.FRAMES) == GRANTED_QOS1
        public = received(consumer, 5.0)
        frames = received(services, 0.5)
        assert frames, "no frames on the bus"
        assert topics.telemetry(MAST) in public and topics.telemetry("uav1") in public, sorted(set(public))
        assert any(mqtt.topic_matches_sub(Filters.DETECTIONS, t) for t in public), sorted(set(public))
        assert not [t for t in public if mqtt.topic_matches_sub(Filters.FRAMES, t)], "raw frames reached the consumer"
        # it publishes nothing: a command is refused, and the camera's command topic carries only the officer's
        command = topics.command(MAST, "thermal", CommandKind.ZOOM)
        assert services.subscribe(Filters.COMMANDS) == GRANTED_QOS1
        forged = json.dumps({"asset": MAST, "camera": "thermal", "kind": "zoom", "zoom": 4.0}).encode()
        assert consumer.publish(command, forged) == NOT_AUTHORIZED
        status, sent = request(stack, "POST", "/api/v1/commands/zoom", WIDEST)
        assert status in (200, 201, 202), status
        delivered = [m for m in services.until(command, timeout_s=10) if m.topic == command]
        assert json.loads(delivered[0].payload)["id"] == sent["id"], delivered[0].payload[:200]
    finally:
        for p in probes:
            p.close()
    page.screenshot(path=str(shots / "officer-mqtt-consumer.png"))
