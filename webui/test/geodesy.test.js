// Geodesics against pyproj's Geod (WGS84) and declination against pygeomag's WMM2025 (an independent
// implementation of the same model), figures computed with those libraries.
import { test } from "node:test";
import assert from "node:assert/strict";
import { circle, decimalYear, declination, destination, inverse, magneticBearing, MAGNETIC_MODEL } from "../src/core/geodesy.js";

const near = (a, b, tol, what) => assert.ok(Math.abs(a - b) <= tol, `${what}: ${a} vs ${b}`);

test("distance and bearing match pyproj's Geod.inv", () => {
  // Geod(ellps="WGS84").inv(23.783, 38.103, 23.80, 38.12) -> az 38.30680, back az -141.68270, 2404.8755 m
  const r = inverse({ lat: 38.103, lon: 23.783 }, { lat: 38.12, lon: 23.8 });
  near(r.distanceM, 2404.8755, 1e-3, "distance");
  near(r.azimuthDeg, 38.3068, 1e-4, "azimuth");
  near(r.finalAzimuthDeg, -141.6827048 + 180, 1e-4, "final azimuth (back azimuth turned round)");
  const p = destination(38.103, 23.783, r.azimuthDeg, r.distanceM);
  near(p.lat, 38.12, 1e-9, "direct lat");
  near(p.lon, 23.8, 1e-9, "direct lon");
});

test("a range ring is a geodesic circle", () => {
  const ring = circle(38.103, 23.783, 500, 36);
  assert.equal(ring.length, 36);
  for (const [lat, lon] of ring) near(inverse({ lat: 38.103, lon: 23.783 }, { lat, lon }).distanceM, 500, 1e-6, "radius");
});

test("declination matches pygeomag's WMM2025 within 0.05 degrees", () => {
  const cases = [
    [38.103, 23.783, "2026-07-02T12:00:00Z", 5.157],
    [43.2951, 5.369, "2026-07-02T12:00:00Z", 2.792],
    [-33.9, 18.4, "2027-01-01T00:00:00Z", -26.821],
    [64.0, -21.9, "2025-07-02T12:00:00Z", -11.358],
  ];
  for (const [lat, lon, when, want] of cases) {
    const d = declination(lat, lon, 0, new Date(when));
    near(d.deg, want, 0.05, `${lat}, ${lon} at ${when}`);
    assert.equal(d.model, "WMM2025");
    assert.ok(d.valid);
  }
  assert.equal(declination(38, 23, 0, new Date("2031-01-01T00:00:00Z")).valid, false);
  assert.deepEqual([MAGNETIC_MODEL.validFrom, MAGNETIC_MODEL.validUntil], [2025, 2030]);
});

test("decimal years and magnetic bearings", () => {
  near(decimalYear(new Date("2026-07-02T12:00:00Z")), 2026.5, 1e-3, "mid-year");
  assert.equal(magneticBearing(10, 5.2).toFixed(1), "4.8");
  assert.equal(magneticBearing(2, 5).toFixed(1), "357.0");
});
