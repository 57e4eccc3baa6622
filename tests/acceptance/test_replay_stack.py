"""Replay on the shipped stack, in Chromium: the demo is recorded, an event row's Replay shows its first-seen frame.

- after 40-60 s of the demo recorded, the Replay button of an object's row replays its camera: the video pane says
  REPLAY with the time, the timeline under it shows the recorded spans, and the frame on screen is the one
  captured when the object was first seen (the video's time mapped through the clip's ``X-Clip-Start`` and its
  first frame's media time, within one frame period; and the picture itself is that frame of the clip, within one
  frame, compared with the clip decoded here);
- Play goes on into the next clip; a click on the timeline replays from the time under it;
- "Live" returns to the live video in one click.
"""

from __future__ import annotations

import io
import re
import urllib.parse
import urllib.request
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import av
import cv2
import numpy as np
import pytest

from bench.support.polling import wait_until
from tests.acceptance.shipped import Stack
from tests.acceptance.test_video_stack import assert_plays
from tests.e2e.observe import video_state

pytestmark = [pytest.mark.slow, pytest.mark.browser, pytest.mark.timeout(600)]

CAMERAS = ("uav1/rgb", "mast1/thermal")
LEAD_S = 3.0
"""The workstation's replay from an event starts this long before first seen (app/replay.js EVENT_LEAD_MS)."""
CLIP_S = 30.0
FIRST_CLIP_S = 5.0
"""The first clip of a replay ends this long after the chosen time (app/replay.js FIRST_CLIP_MS)."""
RECORDED_S = 40.0
"""How much of the demo is recorded before the replay (the issue: record the demo for about a minute)."""
REPLAY_CAPTION = re.compile(r"^REPLAY \S+ \d\d:\d\d:\d\d\.\d{3}$")
"""The video pane's caption once the replayed frame is shown: the camera and that frame's capture time."""
GRAB_W, GRAB_H = 160, 90
GRAB = """([w, h]) => {
  const v = document.querySelector("video.video");
  const c = document.createElement("canvas");
  c.width = w;
  c.height = h;
  const g = c.getContext("2d");
  g.drawImage(v, 0, 0, c.width, c.height);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  const y = [];
  for (let i = 0; i < d.length; i += 4) y.push(Math.round(0.299 * d[i] + 0.587 * d[i + 1] + 0.114 * d[i + 2]));
  return y;
}"""
"""The luma of the frame on screen, scaled to GRAB_W x GRAB_H."""
LAST_SPAN = """() => {
  const spans = document.querySelectorAll("#timeline .tl-span");
  if (!spans.length) return null;
  const s = spans[spans.length - 1];
  const r = s.getBoundingClientRect();
  const x = r.left + r.width / 2, y = r.top + r.height / 2;
  return { start: s.dataset.start, end: s.dataset.end, x, y, width: r.width };
}"""
"""The newest recorded span on the timeline: its times and the page point at its middle (read at once)."""
REPLAY_SHOWN = """() => {
  const v = document.querySelector("video.video");
  const p = document.querySelector(".player");
  return { replay: p.classList.contains("replay"), clipStart: v.dataset.clipStart || null, time: v.currentTime,
    ready: v.readyState, seeking: v.seeking, paused: v.paused, live: Boolean(v.srcObject),
    caption: document.querySelector(".video-caption").textContent,
    spans: document.querySelectorAll("#timeline .tl-span").length };
}"""


def iso(t: datetime) -> str:
    return t.isoformat().replace("+00:00", "Z")


def parse(text: str) -> datetime:
    return datetime.fromisoformat(text.replace("Z", "+00:00"))


SEEN: dict[str, object] = {}
"""What the last look at the recordings and objects found (for the failure message)."""


def recorded_event(stack: Stack) -> tuple[str, str, datetime] | None:
    """An object (camera, object id, first seen) whose first-seen frame is recorded, once RECORDED_S of its camera
    are (a loaded machine may leave gaps: the moment itself must lie inside a segment)."""
    now = datetime.now(UTC)
    for camera in CAMERAS:
        asset, name = camera.split("/")
        q = urllib.parse.urlencode({"start": iso(now - timedelta(minutes=10)), "end": iso(now)})
        segments = [
            (parse(s["start"]), parse(s["end"])) for s in stack.api(f"/api/v1/recordings/{asset}/{name}?{q}")["items"]
        ]
        recorded = sum((e - b).total_seconds() for b, e in segments)
        objects = stack.api(f"/api/v1/objects?asset={asset}&camera={name}&limit=200")["items"]
        SEEN[camera] = {"segments": len(segments), "recorded_s": round(recorded, 1), "objects": len(objects)}
        if recorded < RECORDED_S:
            continue
        newest: set[str] = set()
        for o in objects:  # newest first: an object that came back has a newer event, the one its row replays
            if o["object_id"] in newest:
                continue
            newest.add(o["object_id"])
            first = parse(o["first_seen"])
            inside = (b + timedelta(seconds=LEAD_S) <= first <= e - timedelta(seconds=1) for b, e in segments)
            after = (b <= first + timedelta(seconds=FIRST_CLIP_S + 4) <= e for b, e in segments)
            if any(inside) and any(after):
                return camera, o["object_id"], first
    return None


def frame_time(page: Any) -> datetime | None:
    """The capture time of the replayed frame on screen, as the video pane states it."""
    value = page.evaluate("document.querySelector('.video-caption').dataset.captureTime || null")
    return parse(value) if value else None


def clip_frames(stack: Stack, camera: str, start: datetime, end: datetime) -> tuple[datetime, list[tuple[float, Any]]]:
    """The MP4 clip the workstation asks for, decoded here: X-Clip-Start and (media time, small luma) per frame."""
    asset, name = camera.split("/")
    q = urllib.parse.urlencode({"start": iso(start), "end": iso(end), "format": "mp4"})
    req = urllib.request.Request(
        f"{stack.url}/api/v1/recordings/{asset}/{name}/clip?{q}", headers={"Authorization": f"Bearer {stack.token}"}
    )
    with urllib.request.urlopen(req, timeout=60) as res:
        first = parse(res.headers["X-Clip-Start"])
        body = res.read()
    frames = []
    with av.open(io.BytesIO(body), "r") as container:
        stream = container.streams.video[0]
        for frame in container.decode(stream):
            assert frame.pts is not None and stream.time_base is not None
            luma = cv2.resize(frame.to_ndarray(format="gray"), (GRAB_W, GRAB_H), interpolation=cv2.INTER_AREA)
            frames.append((float(frame.pts * stream.time_base), luma.astype(np.float32)))
    return first, frames


def test_an_event_rows_replay_shows_its_first_seen_frame_and_live_returns(stack: Stack, page: Any, shots: Path) -> None:
    # record the demo: at least RECORDED_S, until an object's first sighting lies inside what was recorded
    found = wait_until(lambda: recorded_event(stack), timeout=240, step=3.0)
    assert found, f"no object was first seen inside the recorded video: {SEEN}"
    camera, object_id, first_seen = found
    page.check("#filter-ended")  # the object may have ended already
    row = f"#event-list li[data-id='{object_id}']"
    page.wait_for_selector(row, timeout=30_000)
    page.click(f"{row} .ev-replay")
    shown = wait_until(
        lambda: (
            (s := page.evaluate(REPLAY_SHOWN))["replay"]
            and s["clipStart"]
            and s["ready"] >= 2
            and not s["seeking"]
            and REPLAY_CAPTION.match(s["caption"])
            and s
        ),
        timeout=30,
        step=0.1,
    )
    assert shown, page.evaluate(REPLAY_SHOWN)
    assert shown["paused"], "replay from an event holds on the first-seen frame"
    assert camera in shown["caption"], shown
    assert shown["spans"] >= 1, "the timeline shows the recorded spans"
    page.screenshot(path=str(shots / "replay-event.png"))

    # the same clip, decoded here: the workstation's X-Clip-Start, the frame period, the first frame's media time
    start = first_seen - timedelta(seconds=LEAD_S)
    clip_start, frames = clip_frames(stack, camera, start, start + timedelta(seconds=CLIP_S + LEAD_S))
    row_first = page.get_attribute(row, "data-first-seen")
    assert parse(shown["clipStart"]) == clip_start, (shown, clip_start, first_seen, row_first)
    period = float(np.median(np.diff([t for t, _ in frames])))
    first_media = frames[0][0]
    at = clip_start + timedelta(seconds=shown["time"] - first_media)
    assert abs((at - first_seen).total_seconds()) <= period, (at, first_seen, period)
    # the picture: the decoded frame it is closest to is the one captured at first seen, within one frame
    grabbed = np.asarray(page.evaluate(GRAB, [GRAB_W, GRAB_H]), np.float32).reshape(GRAB_H, GRAB_W)
    diffs = [float(np.mean(np.abs(luma - grabbed))) for _, luma in frames]
    best = int(np.argmin(diffs))
    best_at = clip_start + timedelta(seconds=frames[best][0] - first_media)
    assert abs((best_at - first_seen).total_seconds()) <= period + 1e-3, (best_at, first_seen, period, diffs[best])

    # Play: the replay goes on past the first clip (5 s after first seen) into the next one, fetched meanwhile
    page.click("#replay-play")
    on = first_seen + timedelta(seconds=FIRST_CLIP_S + 1.5)
    went_on = wait_until(lambda: (t := frame_time(page)) is not None and t >= on, timeout=45, step=0.2)
    assert went_on, (frame_time(page), on, page.evaluate(REPLAY_SHOWN))
    assert page.evaluate(REPLAY_SHOWN)["clipStart"] != shown["clipStart"], "the next clip plays"

    # a click on the timeline replays from the time under it: the middle of a recorded span
    span = page.evaluate(LAST_SPAN)
    assert span is not None, "no recorded span on the timeline"
    start, end = parse(span["start"]), parse(span["end"])
    page.mouse.click(span["x"], span["y"])
    aimed = start + (end - start) / 2
    px_s = (end - start).total_seconds() / span["width"] if span["width"] > 1 else 1.0
    landed = wait_until(
        lambda: (t := frame_time(page)) is not None and abs((t - aimed).total_seconds()) <= 2 * px_s + 2.0,
        timeout=30,
        step=0.2,
    )
    assert landed, (frame_time(page), aimed, px_s)
    page.screenshot(path=str(shots / "replay-timeline.png"))

    # Live: one click back to the live video
    page.click("#replay-live")
    back = wait_until(lambda: (s := page.evaluate(REPLAY_SHOWN))["live"] and not s["replay"], timeout=15, step=0.1)
    assert back, page.evaluate(REPLAY_SHOWN)
    assert_plays(page, camera)
    assert video_state(page)["time"] > 0
    page.screenshot(path=str(shots / "replay-live.png"))
