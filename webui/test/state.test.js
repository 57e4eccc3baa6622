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
