// Distances and bearings on the WGS84 ellipsoid (GeographicLib's geodesics), magnetic declination from the
// World Magnetic Model (WMM2025 through the `magvar` package) and range rings as geodesic circles.

import * as geodesicModule from "geographiclib-geodesic";
import * as magvarModule from "magvar";

// ES builds expose named exports, the CommonJS builds node's tests load expose one object
const geodesic = geodesicModule.Geodesic ? geodesicModule : Reflect.get(geodesicModule, "default");
const wmm = magvarModule.magneticField ? magvarModule : Reflect.get(magvarModule, "default");
const WGS84 = geodesic.Geodesic.WGS84;

export const MAGNETIC_MODEL = { name: "WMM2025", validFrom: wmm.MODEL_EPOCH, validUntil: wmm.MODEL_VALID_UNTIL };

/** Degrees in [0, 360). */
export function normalize(deg) {
  return ((deg % 360) + 360) % 360;
}

/** Geodesic from a to b ({lat, lon}): distance (m), initial and final true azimuths (deg from true north). */
export function inverse(a, b) {
  const r = WGS84.Inverse(a.lat, a.lon, b.lat, b.lon);
  return { distanceM: r.s12, azimuthDeg: normalize(r.azi1), finalAzimuthDeg: normalize(r.azi2) };
}

/** The point `distanceM` along the geodesic leaving (lat, lon) at `azimuthDeg`. */
export function destination(lat, lon, azimuthDeg, distanceM) {
  const r = WGS84.Direct(lat, lon, azimuthDeg, distanceM);
  return { lat: r.lat2, lon: r.lon2 };
}

/** A geodesic circle of `radiusM` around (lat, lon) as [lat, lon] vertices. */
export function circle(lat, lon, radiusM, vertices = 72) {
  const out = [];
  for (let i = 0; i < vertices; i++) {
    const p = destination(lat, lon, (360 * i) / vertices, radiusM);
    out.push([p.lat, p.lon]);
  }
  return out;
}

/** Decimal year of a date (UTC), as the WMM counts time. */
export function decimalYear(date) {
  const y = date.getUTCFullYear();
  const start = Date.UTC(y, 0, 1);
  return y + (date.getTime() - start) / (Date.UTC(y + 1, 0, 1) - start);
}

/**
 * Magnetic declination at a point and date: {deg (east positive), decimalYear, model, valid}. `valid` is false
 * outside the model's validity period (the figure is then an extrapolation).
 */
export function declination(lat, lon, altM = 0, date = new Date()) {
  const year = decimalYear(date);
  const field = wmm.calculateMagneticField(year, lat, lon, altM / 1000);
  const valid = year >= MAGNETIC_MODEL.validFrom && year < MAGNETIC_MODEL.validUntil;
  return { deg: field.declination, decimalYear: year, model: MAGNETIC_MODEL.name, valid };
}

/** Magnetic bearing from a true one and the declination (east positive). */
export function magneticBearing(trueDeg, declinationDeg) {
  return normalize(trueDeg - declinationDeg);
}
