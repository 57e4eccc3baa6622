// Footprints, ellipses and oriented boxes against hand-computed flat-earth geometry.
import { test } from "node:test";
import assert from "node:assert/strict";
import {
  footprint,
  cameraFootprint,
  poseIsPlaceable,
  ellipse,
  orientedRectangle,
  toLocal,
  heightAboveGround,
  verticalFov,
  bearing,
} from "../src/core/geo.js";

const near = (a, b, tol, what) => assert.ok(Math.abs(a - b) <= tol, `${what}: ${a} vs ${b}`);
const base = { lat: 37.942, lon: 23.646, alt_m: 100, alt_ref: "home" };

test("nadir camera footprint is the FOV rectangle under the camera", () => {
  const pose = { position: base, platform: { yaw_deg: 0, pitch_deg: 0, roll_deg: 0 }, gimbal: { yaw_deg: 0, pitch_deg: -90, roll_deg: 0, frame: "earth" } };
  const corners = footprint(pose, 90, 90, 100);
  const local = corners.map(([lat, lon]) => toLocal(base.lat, base.lon, lat, lon));
  // straight down, yaw 0: image top points north, image right points east; tan(45) * 100 m = 100 m
  near(local[0].north, 100, 0.5, "top-left north");
  near(local[0].east, -100, 0.5, "top-left east");
  near(local[2].north, -100, 0.5, "bottom-right north");
  near(local[2].east, 100, 0.5, "bottom-right east");
});

test("oblique camera looks along the platform heading", () => {
  const pose = { position: base, platform: { yaw_deg: 90, pitch_deg: 0, roll_deg: 0 }, gimbal: { yaw_deg: 0, pitch_deg: -45, roll_deg: 0, frame: "platform" } };
  const corners = footprint(pose, 20, 10, 100);
  const centre = corners.map(([lat, lon]) => toLocal(base.lat, base.lon, lat, lon)).reduce((a, c) => ({ north: a.north + c.north / 4, east: a.east + c.east / 4 }), { north: 0, east: 0 });
  // looking east, 45 degrees down from 100 m: the centre is about 100 m east
  assert.ok(centre.east > 90 && centre.east < 115, `east ${centre.east}`);
  near(centre.north, 0, 1, "north");
  // the far edge (image top) is farther than the near edge (image bottom)
  const far = toLocal(base.lat, base.lon, ...corners[0]).east;
  const nearEdge = toLocal(base.lat, base.lon, ...corners[3]).east;
  assert.ok(far > nearEdge);
});

test("rays above the horizon are cut at the range limit", () => {
  const pose = { position: base, platform: { yaw_deg: 0, pitch_deg: 0, roll_deg: 0 }, gimbal: { yaw_deg: 0, pitch_deg: -5, roll_deg: 0, frame: "earth" } };
  const corners = footprint(pose, 60, 30, 100, 2000);
  for (const c of corners) {
    const d = toLocal(base.lat, base.lon, ...c);
    assert.ok(Math.hypot(d.north, d.east) <= 2000.5);
  }
  assert.equal(footprint(pose, 60, 30, 0), null);
});

test("height above ground uses home altitude, else the configured ground", () => {
  assert.equal(heightAboveGround({ alt_m: 80, alt_ref: "home" }, undefined, 0), 80);
  assert.equal(heightAboveGround({ alt_m: 180, alt_ref: "ellipsoid" }, 100, 0), 80);
  assert.equal(heightAboveGround({ alt_m: 180, alt_ref: "msl" }, undefined, 30), 150);
  near(verticalFov(90, 16, 9), 58.7, 0.1, "vfov");
});

test("ellipse major axis points along its azimuth", () => {
  const pts = ellipse(base.lat, base.lon, 10, 2, 90, 4);
  const first = toLocal(base.lat, base.lon, ...pts[0]);
  near(first.east, 10, 0.01, "east");
  near(first.north, 0, 0.01, "north");
  const second = toLocal(base.lat, base.lon, ...pts[1]);
  near(second.north, -2, 0.01, "minor axis south of an east major axis");
});

test("oriented rectangle is long along its heading", () => {
  const c = orientedRectangle(base.lat, base.lon, 20, 4, 0).map((p) => toLocal(base.lat, base.lon, ...p));
  near(c[0].north, 10, 0.01, "bow");
  near(Math.abs(c[0].east), 2, 0.01, "beam");
  near(bearing([base.lat, base.lon], orientedRectangle(base.lat, base.lon, 20, 0, 30)[0]), 30, 0.5, "bearing");
});

test("reported sensor corners are drawn as they are; without them the pose's footprint", () => {
  const pose = { position: base, platform: { yaw_deg: 0, pitch_deg: 0, roll_deg: 0 }, gimbal: { yaw_deg: 0, pitch_deg: -90, roll_deg: 0, frame: "platform" } };
  const reported = [
    { lat: 37.943, lon: 23.645 },
    { lat: 37.943, lon: 23.647 },
    { lat: 37.941, lon: 23.647 },
    { lat: 37.941, lon: 23.645 },
  ];
  const drawn = cameraFootprint(pose, reported, 90, 90, 100);
  assert.equal(drawn.source, "reported");
  assert.deepEqual(drawn.corners, [[37.943, 23.645], [37.943, 23.647], [37.941, 23.647], [37.941, 23.645]]);
  const computed = cameraFootprint(pose, null, 90, 90, 100);
  assert.equal(computed.source, "computed");
  assert.deepEqual(computed.corners, footprint(pose, 90, 90, 100));
  assert.equal(cameraFootprint(pose, reported.slice(0, 3), 90, 90, 100).source, "computed");
});

test("a pose with its platform attitude unknown is not placed unless the gimbal is earth-referenced", () => {
  const bodyGimbal = { position: base, platform: null, gimbal: { yaw_deg: 0, pitch_deg: -60, roll_deg: 0, frame: "platform" } };
  assert.equal(poseIsPlaceable(bodyGimbal), false);
  assert.equal(cameraFootprint(bodyGimbal, null, 60, 40, 100), null);
  const earthGimbal = { ...bodyGimbal, gimbal: { ...bodyGimbal.gimbal, frame: "earth" } };
  assert.equal(poseIsPlaceable(earthGimbal), true);
  assert.equal(cameraFootprint(earthGimbal, null, 60, 40, 100).source, "computed");
});
