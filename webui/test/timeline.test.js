// Box selection by capture time, display/image scaling, the SSE parser and backoff.
import { test } from "node:test";
import assert from "node:assert/strict";
import { BoxTimeline } from "../src/core/timeline.js";
import { contentRect, dragToBox, toDisplay, toImage } from "../src/core/scale.js";
import { SseParser, backoff } from "../src/core/sse.js";

test("a frame gets the newest boxes captured at or before it, within the hold", () => {
  const t = new BoxTimeline();
  t.add("det", 1000, { n: 1 });
  t.add("det", 1200, { n: 2 });
  t.add("det", 1100, { n: 1.5 });
  t.add("track:a", 1150, { n: "a" });
  assert.deepEqual(t.at(1120, 300).map((e) => e.item.n).sort(), [1.5]);
  assert.deepEqual(t.at(1199, 300).map((e) => e.item.n).sort(), [1.5, "a"]);
  assert.deepEqual(t.at(1210, 300, 0).map((e) => e.item.n).sort(), [2, "a"]);
  assert.equal(t.at(1600, 300).length, 0, "older than the hold");
  assert.equal(t.at(990, 300, 20).length, 1, "lead lets a box of the next few ms show");
});

test("a lost track hides its box; pruning bounds memory", () => {
  const t = new BoxTimeline({ horizonMs: 1000, maxPerKey: 8 });
  t.add("track:a", 100, { n: 1 });
  t.add("track:a", 200, null);
  assert.equal(t.at(250, 500).length, 0);
  for (let i = 0; i < 100; i++) t.add("det", 1000 + i, { i });
  assert.equal(t.byKey.get("det").length, 8);
  t.prune(2050);
  assert.equal(t.size, 8, "entries within the horizon stay");
  assert.ok(!t.byKey.has("track:a"), "a key whose entries are all past the horizon goes");
  t.prune(5000);
  assert.equal(t.size, 0);
});

test("display and image coordinates round-trip through a letterboxed video", () => {
  const r = contentRect(800, 600, 1280, 720);
  assert.deepEqual(r, { x: 0, y: 75, w: 800, h: 450 });
  const p = toImage(400, 300, r, 1280, 720);
  assert.deepEqual(p, { u: 640, v: 360 });
  const box = dragToBox({ x: 200, y: 187.5 }, { x: 100, y: 75 }, r, 1280, 720);
  assert.deepEqual(box, { x1: 160, y1: 0, x2: 320, y2: 180 });
  const d = toDisplay(box, r, 1280, 720);
  assert.deepEqual(d, { x: 100, y: 75, w: 100, h: 112.5 });
  assert.equal(dragToBox({ x: 10, y: 100 }, { x: 11, y: 101 }, r, 1280, 720), null, "a click is no box");
});

test("the SSE parser handles chunks, ids, comments and multi-line data", () => {
  const got = [];
  let retry = null;
  const p = new SseParser((m) => got.push(m), (ms) => (retry = ms));
  p.push(": keepalive\n\nid: 7\nevent: localized\ndata: {\"a\":");
  p.push("1}\n\nretry: 3000\ndata: x\r\ndata: y\n\n");
  assert.deepEqual(got, [
    { event: "localized", data: '{"a":1}', id: "7" },
    { event: "message", data: "x\ny", id: null },
  ]);
  assert.equal(retry, 3000);
});

test("reconnect backoff doubles up to its cap", () => {
  const one = () => 1;
  assert.equal(backoff(0, 500, 15000, one), 500);
  assert.equal(backoff(3, 500, 15000, one), 4000);
  assert.equal(backoff(20, 500, 15000, one), 15000);
  assert.ok(backoff(2, 500, 15000, () => 0) >= 1000);
});
