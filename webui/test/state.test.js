// The workstation's state: objects keyed by their track id, fixes of no track left out.
import { test } from "node:test";
import assert from "node:assert/strict";
import { State } from "../src/core/state.js";

function fix(object_id, asset, seconds, extra = {}) {
  return {
    object_id,
    asset,
    camera: "rgb",
    source: "detection",
    tracked: true,
    capture_time: new Date(Date.UTC(2026, 0, 1, 0, 0, seconds)).toISOString(),
    position: { lat: 38.1 + seconds * 1e-5, lon: 23.7 },
    ...extra,
  };
}

test("one object per track id, the same number on two cameras being two objects", () => {
  const state = new State();
  const seen = [];
  state.on("object", (o) => seen.push(o.id));
  state.applyLocalized(fix("uav1.rgb.tq3k8w1f2a-m1", "uav1", 0));
  state.applyLocalized(fix("mast1.rgb.tq3k9x0b7c-m1", "mast1", 1));
  state.applyLocalized(fix("uav1.rgb.tq3k8w1f2a-m1", "uav1", 2));
  assert.deepEqual([...state.objects.keys()], ["mast1.rgb.tq3k9x0b7c-m1", "uav1.rgb.tq3k8w1f2a-m1"]);
  assert.equal(state.getObject("uav1.rgb.tq3k8w1f2a-m1").points.length, 2);
  assert.equal(seen.length, 3);
});

test("a fix of no confirmed track makes no object; a single-object track's does", () => {
  const state = new State();
  assert.equal(state.applyLocalized(fix("f00d:mot:0", "uav1", 0, { tracked: false })), null);
  assert.equal(state.objects.size, 0);
  state.applyLocalized(fix("5c2e9a", "uav1", 1, { tracked: false, source: "track" }));
  assert.deepEqual([...state.objects.keys()], ["5c2e9a"]);
});

function event(object_id, phase, lastSeconds, extra = {}) {
  return {
    object_id,
    event_id: `ev-${object_id}`,
    phase,
    asset: "uav1",
    camera: "rgb",
    label: "person",
    best_score: 0.9,
    first_seen: new Date(Date.UTC(2026, 0, 1, 0, 0, 0)).toISOString(),
    last_seen: new Date(Date.UTC(2026, 0, 1, 0, 0, lastSeconds)).toISOString(),
    position: { lat: 38.1, lon: 23.7 },
    ce90_m: 4,
    le90_m: 1,
    speed_mps: 1.2,
    heading_deg: 90,
    trajectory: [{ time: new Date(Date.UTC(2026, 0, 1)).toISOString(), lat: 38.1, lon: 23.7, ce90_m: 4 }],
    ...extra,
  };
}

test("object events update the object of their id in place: phase, ended, and a fix after the end revives it", () => {
  const state = new State();
  state.applyLocalized(fix("uav1.rgb.tq3k8w1f2a-m1", "uav1", 1));
  state.applyObjectEvent(event("uav1.rgb.tq3k8w1f2a-m1", "new", 1));
  const o = state.getObject("uav1.rgb.tq3k8w1f2a-m1");
  assert.equal(o.event.phase, "new");
  assert.equal(o.ended, false);
  state.applyObjectEvent(event("uav1.rgb.tq3k8w1f2a-m1", "end", 5));
  assert.equal(state.objects.size, 1);
  assert.equal(o.ended, true);
  state.applyObjectEvent(event("uav1.rgb.tq3k8w1f2a-m1", "update", 3));  // older than the end: left
  assert.equal(o.event.phase, "end");
  state.applyLocalized(fix("uav1.rgb.tq3k8w1f2a-m1", "uav1", 9));  // re-acquired, the same id
  assert.equal(o.ended, false);
});

test("an object known only from its event (REST catch-up) has a position, error and trail", () => {
  const state = new State();
  const o = state.applyObjectEvent(event("mast1.rgb.tq3k9x0b7c-m4", "end", 30));
  assert.equal(o.fix.position.lat, 38.1);
  assert.equal(o.fix.uncertainty.ce90_m, 4);
  assert.equal(o.points.length, 1);
  assert.equal(o.ended, true);
});
