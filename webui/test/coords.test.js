// Coordinate formats and parsing against values worked out by hand and from pyproj/UTM.
import { test } from "node:test";
import assert from "node:assert/strict";
import { formatPosition, parsePosition, toUtm, utmZone, toMgrs } from "../src/core/coords.js";

const near = (a, b, tol, what) => assert.ok(Math.abs(a - b) <= tol, `${what}: ${a} vs ${b}`);

test("UTM zones with the Norway and Svalbard exceptions", () => {
  assert.equal(utmZone(38.1, 23.78), 34);
  assert.equal(utmZone(60, 5), 32); // Bergen: zone 32, not 31
  assert.equal(utmZone(78, 15), 33); // Svalbard
  assert.equal(utmZone(-33.9, 18.4), 34);
  assert.equal(utmZone(0, 179.5), 60);
  assert.equal(utmZone(0, -180), 1);
});

test("UTM of a point in Athens matches pyproj (EPSG:32634)", () => {
  // pyproj: Transformer.from_crs(4326, 32634, always_xy=True).transform(23.783, 38.103)
  const u = toUtm(38.103, 23.783);
  assert.equal(u.zone, 34);
  assert.equal(u.hemisphere, "N");
  near(u.easting, 744020.92, 0.05, "easting");
  near(u.northing, 4220901.83, 0.05, "northing");
  assert.equal(formatPosition(38.103, 23.783, "utm"), "34N 744020 4220901");
  const south = toUtm(-33.9249, 18.4241);
  assert.equal(south.hemisphere, "S");
  near(south.easting, 261881.60, 0.05, "southern easting (EPSG:32734)");
  near(south.northing, 6243182.35, 0.05, "southern northing");
});

test("MGRS, DMS and decimal text", () => {
  assert.equal(toMgrs(38.103, 23.783), "34S GH 44020 20901");
  assert.equal(formatPosition(38.103, 23.783, "mgrs"), "34S GH 44020 20901");
  assert.equal(formatPosition(38.103, 23.783, "dms"), "38\u00b006\u203210.8\u2033N 023\u00b046\u203258.8\u2033E");
  assert.equal(formatPosition(-33.9249, -18.4241, "dms"), "33\u00b055\u203229.6\u2033S 018\u00b025\u203226.8\u2033W");
  assert.equal(formatPosition(38.103, 23.783, "dd"), "38.10300, 23.78300");
  assert.equal(formatPosition(NaN, 1, "dd"), "");
});

test("parsing every format back to the same point", () => {
  for (const format of ["mgrs", "utm", "dd", "dms"]) {
    const text = formatPosition(38.103, 23.783, format);
    const p = parsePosition(text);
    assert.ok(p, `${format}: ${text}`);
    assert.equal(p.format, format);
    near(p.lat, 38.103, 2e-5, `${format} lat`);
    near(p.lon, 23.783, 2e-5, `${format} lon`);
  }
  const compact = parsePosition("34sgh4402020901");
  near(compact.lat, 38.103, 2e-5, "lower-case compact MGRS");
  const coarse = parsePosition("34S GH 440 209"); // 100 m square
  near(coarse.lat, 38.103, 1e-3, "100 m MGRS");
  const dms = parsePosition(`38 06 10.8 N, 23 46 58.8 E`);
  near(dms.lon, 23.783, 2e-5, "spaced DMS");
  const swapped = parsePosition(`23°46'58.8"E 38°06'10.8"N`);
  near(swapped.lat, 38.103, 2e-5, "longitude given first");
});

test("nonsense is refused", () => {
  for (const bad of ["", "hello", "34S GH 4402 209", "61N 500000 4000000", "95, 10", "34I GH 1 1", "38N 23E"]) {
    assert.equal(parsePosition(bad), null, bad);
  }
});
