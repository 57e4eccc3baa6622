// The video delay that lets late analysis boxes meet their frames.
import { test } from "node:test";
import assert from "node:assert/strict";

import { BoxLag } from "../src/core/boxlag.js";

test("box lag: the video waits as long as most boxes take, within the setting and the cap", () => {
  const lag = new BoxLag({ size: 20, quantile: 0.9, marginMs: 150, maxMs: 3000 });
  assert.equal(lag.delayFor(200), 200); // no boxes yet: the officer's setting
  lag.add(10_000, 11_000);
  assert.equal(lag.delayFor(200), 1150); // the first late box already holds the video
  lag.clear();
  for (let i = 0; i < 20; i++) lag.add(10_000, 10_000 + 1400 + (i % 4) * 20); // boxes 1.4 to 1.46 s late
  assert.equal(lag.delayFor(200), 1460 + 150);
  assert.equal(lag.delayFor(2500), 2500); // never less than the setting
  for (let i = 0; i < 20; i++) lag.add(0, 9000); // 9 s late: capped
  assert.equal(lag.delayFor(200), 3000);
  lag.add(5000, 4000); // a box from the future (clock skew) is ignored
  lag.clear();
  for (let i = 0; i < 20; i++) lag.add(0, 50); // fast boxes: back to the setting
  assert.equal(lag.delayFor(200), 200);
});
