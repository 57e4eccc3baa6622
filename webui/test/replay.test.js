// Replay: the timeline's window maths, recorded spans, clip planning and clock, map positions, and the
// controller's clip scheduling (the next clip fetched before this one ends, played on from the frame after).
import { test } from "node:test";
import assert from "node:assert/strict";
import {
  ClipClock, TimeWindow, clipRange, nextClipRange, objectPaths, playableFrom, positionAt, prefetchDue, recordedSpans,
} from "../src/core/replaytime.js";
import { CLIP_MS, EVENT_LEAD_MS, FIRST_CLIP_MS, PREFETCH_MS, ReplayControl } from "../src/app/replay.js";
import { fixItem } from "../src/app/boxes.js";
import { State } from "../src/core/state.js";

const T0 = Date.parse("2026-12-20T06:00:00Z");
const iso = (t) => new Date(t).toISOString();

test("the window maps times to x and back, zooms around a time and scrolls, never past now", () => {
  const w = new TimeWindow(T0, 600e3);
  assert.equal(w.startMs, T0 - 600e3);
  assert.equal(w.x(T0 - 300e3, 1000), 500);
  assert.equal(w.time(250, 1000), T0 - 450e3);
  w.zoom(0.5, T0 - 300e3, T0);
  assert.equal(w.spanMs, 300e3);
  assert.equal(w.x(T0 - 300e3, 1000), 500, "the time under the pointer stays where it was");
  w.zoom(1e-6, T0, T0);
  assert.equal(w.spanMs, 10e3, "zoom stops at the shortest span");
  w.scroll(60e3, T0);
  assert.equal(w.endMs, T0, "never past now");
  w.scroll(-60e3, T0);
  assert.equal(w.endMs, T0 - 60e3);
  assert.ok(w.reveal(T0, 0.1));
  assert.ok(w.contains(T0) && T0 <= w.endMs - 0.1 * w.spanMs + 1e-6);
  assert.ok(!w.reveal(T0 - 2000), "a time in view does not move the window");
});

test("segments merge into recorded spans clipped to the window; a gap plays what was recorded next", () => {
  const seg = (a, b) => ({ start: iso(T0 + a * 1000), end: iso(T0 + b * 1000) });
  const spans = recordedSpans([seg(20, 30), seg(0, 10), seg(10.2, 20), seg(40, 50)], T0 + 5000, T0 + 45000);
  assert.deepEqual(spans, [
    { startMs: T0 + 5000, endMs: T0 + 30000 },
    { startMs: T0 + 40000, endMs: T0 + 45000 },
  ]);
  assert.equal(playableFrom(spans, T0 + 12000), T0 + 12000);
  assert.equal(playableFrom(spans, T0 + 33000), T0 + 40000, "a click in a gap starts at the next recording");
  assert.equal(playableFrom(spans, T0 + 46000), null);
});

test("clips: from the lead before the time, the next one from where the last was asked to end", () => {
  assert.deepEqual(clipRange(T0, { lengthMs: 30e3, leadMs: 3000 }), { startMs: T0 - 3000, endMs: T0 + 30e3 });
  assert.deepEqual(nextClipRange(T0 + 30e3, 30e3), { startMs: T0 + 30e3, endMs: T0 + 60e3 });
  assert.ok(!prefetchDue(T0 + 19e3, T0 + 30e3, 10e3));
  assert.ok(prefetchDue(T0 + 20e3, T0 + 30e3, 10e3));
});

test("the clip clock maps media time through X-Clip-Start and the first frame's media time", () => {
  const c = new ClipClock(T0, 1.0); // an MP4 whose first frame sits at 1 s, as Chromium reports it
  assert.equal(c.captureMs(1.0), T0);
  assert.equal(c.captureMs(3.5), T0 + 2500);
  assert.equal(c.mediaTime(T0 + 2500), 3.5);
  assert.equal(c.mediaTime(T0 - 5000), 1.0, "never before the first frame");
});

test("objects GeoJSON paths give each object's position at a moment, interpolated", () => {
  const geo = {
    type: "FeatureCollection",
    features: [
      { type: "Feature", geometry: { type: "LineString", coordinates: [[23.0, 38.0], [23.002, 38.001]] },
        properties: { object_id: "t-1", label: "person", first_seen: iso(T0), times: [iso(T0), iso(T0 + 2000)] } },
      { type: "Feature", geometry: { type: "Point", coordinates: [23.1, 38.1] },
        properties: { object_id: "t-2", label: "vehicle", first_seen: iso(T0 + 500), times: [] } },
    ],
  };
  const [a, b] = objectPaths(geo);
  assert.equal(a.id, "t-1");
  const mid = positionAt(a.points, T0 + 1000);
  assert.ok(Math.abs(mid.lat - 38.0005) < 1e-9 && Math.abs(mid.lon - 23.001) < 1e-9);
  assert.equal(positionAt(a.points, T0 - 1), null, "not yet seen");
  assert.deepEqual(positionAt(a.points, T0 + 2500), { lat: 38.001, lon: 23.002 }, "held a moment after");
  assert.equal(positionAt(a.points, T0 + 5000), null);
  assert.deepEqual(b.points, [{ lat: 38.1, lon: 23.1, t: T0 + 500 }]);
});

test("a stored fix becomes the replay overlay's box of its object", () => {
  const box = { x1: 1, y1: 2, x2: 3, y2: 4 };
  const f = { object_id: "t-9", label: "person", score: 0.5, source: "track", frame_seq: 3, capture_time: iso(T0), box };
  assert.deepEqual(fixItem(f), {
    key: "fix:t-9",
    captureMs: T0,
    item: { kind: "track", seq: 3, boxes: [{ box, label: "person", text: "person 50% #t-9" }] },
  });
});

/** The controller against stand-ins: a clip loader, a player, a bar, a map layer and the REST client. */
function rig() {
  const fetched = [];
  const released = [];
  const shown = [];
  const clips = {
    async fetch(asset, camera, startMs, endMs) {
      fetched.push([startMs, endMs]);
      // the clip begins at the keyframe at or before its start (every 2 s here)
      return { url: `blob:${fetched.length}`, clock: new ClipClock(Math.floor((startMs - 1) / 2000) * 2000), startMs, endMs };
    },
    release: (c) => c && released.push(c.url),
  };
  const player = {
    replaying: false,
    paused: false,
    frameMs: NaN,
    boxes: [],
    async replayClip(clip, atMs, play) {
      this.replaying = true;
      this.frameMs = atMs;
      shown.push({ url: clip.url, atMs, play });
    },
    setReplayBoxes(b) {
      this.boxes = b;
    },
    async live() {
      this.replaying = false;
    },
  };
  const modes = [];
  const bar = { window: new TimeWindow(T0 + 60e3, 600e3), setCursor() {}, setMode: (r, p) => modes.push([r, p]),
    setData() {}, follow() {} };
  const layer = { setPaths() {}, at() {}, clear() {} };
  const api = {
    has: () => true,
    async get(path) {
      if (path === "/events") {
        return { items: [{ object_id: "t-1", label: "person", score: 0.9, source: "track", frame_seq: 1,
          capture_time: iso(T0), box: { x1: 0, y1: 0, x2: 1, y2: 1 } }], next_cursor: null };
      }
      return { type: "FeatureCollection", features: [], items: [] };
    },
  };
  const state = new State();
  const cam = { asset: "uav1", camera: "rgb" };
  const errors = [];
  const control = new ReplayControl({ api, state, clips, player, bar, layer, camera: () => cam, watch() {},
    onReplay() {}, onError: (e) => errors.push(e) });
  control.enabled = true;
  return { control, fetched, released, shown, player, modes, state, errors };
}

test("replay from an event fetches its clip from the lead before and holds on the first-seen frame", async () => {
  const { control, fetched, shown, player, state } = rig();
  state.applyObjectEvent({ object_id: "t-1", asset: "uav1", camera: "rgb", label: "person", best_score: 0.9,
    first_seen: iso(T0 + 1234), last_seen: iso(T0 + 9000), phase: "update", trajectory: [], position: { lat: 0, lon: 0 },
    ce90_m: 1, le90_m: 1 });
  await control.replayObject("t-1");
  assert.deepEqual(fetched, [[T0 + 1234 - EVENT_LEAD_MS, T0 + 1234 + FIRST_CLIP_MS]]);
  assert.deepEqual(shown, [{ url: "blob:1", atMs: T0 + 1234, play: false }]);
  assert.equal(player.boxes[0].key, "fix:t-1");
});

test("the next clip is fetched before this one ends and plays on from the frame after the last shown", async () => {
  const { control, fetched, shown, released, player } = rig();
  await control.seek(T0);
  assert.deepEqual(fetched, [[T0, T0 + FIRST_CLIP_MS]], "a short first clip, so its frame shows soon");
  player.paused = true;
  control.frame(T0);
  assert.equal(fetched.length, 1, "held on a frame: nothing more fetched");
  player.paused = false;
  control.frame(T0);
  control.frame(T0 + 40);
  await control.loadingNext;
  assert.deepEqual(fetched, [[T0, T0 + FIRST_CLIP_MS], [T0 + FIRST_CLIP_MS, T0 + FIRST_CLIP_MS + CLIP_MS]],
    "the next one at once (the first is shorter than the prefetch margin), once");
  player.frameMs = T0 + FIRST_CLIP_MS - 33;
  await control.clipEnded();
  assert.deepEqual(shown[1], { url: "blob:2", atMs: T0 + FIRST_CLIP_MS - 32, play: true });
  assert.deepEqual(released, ["blob:1"], "the clip played is freed");
  const second = T0 + FIRST_CLIP_MS;
  control.frame(second + CLIP_MS - PREFETCH_MS - 100);
  assert.equal(fetched.length, 2, "not yet: more than the margin left");
  control.frame(second + CLIP_MS - PREFETCH_MS);
  await control.loadingNext;
  assert.deepEqual(fetched[2], [second + CLIP_MS, second + 2 * CLIP_MS], "from where the second was asked to end");
});

test("a replay with nothing recorded after it stops at the clip's end; Live drops the clips", async () => {
  const r = rig();
  await r.control.seek(T0);
  r.control.clips.fetch = async () => {
    throw new Error("nothing of uav1/rgb was recorded in that range");
  };
  r.control.frame(T0 + FIRST_CLIP_MS - 1000);
  await r.control.loadingNext;
  await r.control.clipEnded();
  assert.deepEqual(r.modes.at(-1), [true, false]);
  assert.match(r.errors[0], /end of the recording/);
  await r.control.live();
  assert.equal(r.player.replaying, false);
  assert.deepEqual(r.released, ["blob:1"]);
  assert.deepEqual(r.modes.at(-1), [false, false]);
});

test("a seek overtaken by a newer one is dropped", async () => {
  const r = rig();
  const first = r.control.seek(T0);
  const second = r.control.seek(T0 + 20e3);
  await Promise.all([first, second]);
  assert.deepEqual(r.shown.map((s) => s.atMs), [T0 + 20e3]);
  assert.deepEqual(r.released, ["blob:1"]);
});
