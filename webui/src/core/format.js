// Short human-readable formats for times, ages, distances, speeds and coordinates.

import { formatPosition } from "./coords.js";

let positionFormat = "dd";

/** The coordinate format every position is shown in (one of coords.js FORMATS; from the settings). */
export function setPositionFormat(format) {
  positionFormat = format;
}

/** Milliseconds since the epoch of an ISO time (NaN when absent). */
export function ms(iso) {
  return iso ? Date.parse(iso) : NaN;
}

/** "12:03:45" in local time. */
export function clock(t) {
  if (!Number.isFinite(t)) return "--:--:--";
  const d = new Date(t);
  return [d.getHours(), d.getMinutes(), d.getSeconds()].map((n) => String(n).padStart(2, "0")).join(":");
}

/** "3 s", "4 min", "2 h" since `t`. */
export function age(t, now = Date.now()) {
  if (!Number.isFinite(t)) return "never";
  const s = Math.max(0, (now - t) / 1000);
  if (s < 60) return `${s.toFixed(s < 10 ? 1 : 0)} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min`;
  return `${Math.floor(s / 3600)} h`;
}

export function speed(mps) {
  return typeof mps === "number" ? `${mps.toFixed(1)} m/s` : "";
}

export function heading(deg) {
  return typeof deg === "number" ? `${Math.round(deg) % 360}\u00b0` : "";
}

/** A position in the chosen format (MGRS, UTM, decimal or DMS). */
export function latlon(lat, lon) {
  return formatPosition(lat, lon, positionFormat);
}

export function metres(m) {
  if (m >= 10000) return `${(m / 1000).toFixed(1)} km`;
  return m >= 1000 ? `${(m / 1000).toFixed(2)} km` : `${m.toFixed(m < 100 ? 1 : 0)} m`;
}
