// Positions as users read and write them: MGRS, UTM, decimal degrees and degrees-minutes-seconds (WGS84).
//
// MGRS through the `mgrs` package (proj4js), UTM through proj4; REST and CoT keep WGS84 decimal degrees, this
// is display and entry only. UTM zones follow the standard exceptions (southern Norway, Svalbard), as MGRS does.

import * as mgrsModule from "mgrs";
import proj4 from "proj4";

// the package's ES build has named exports, its CommonJS build (what node's tests load) one object
const mgrs = mgrsModule.forward ? mgrsModule : Reflect.get(mgrsModule, "default");

export const FORMATS = ["mgrs", "utm", "dd", "dms"];
export const FORMAT_NAMES = { mgrs: "MGRS", utm: "UTM", dd: "Decimal degrees", dms: "Degrees, minutes, seconds" };

/** The UTM zone number of a point (1..60), with the Norway and Svalbard exceptions. */
export function utmZone(lat, lon) {
  const wrapped = ((((lon + 180) % 360) + 360) % 360) - 180;
  let zone = Math.floor((wrapped + 180) / 6) + 1;
  if (lat >= 56 && lat < 64 && wrapped >= 3 && wrapped < 12) zone = 32;
  if (lat >= 72 && lat < 84) {
    if (wrapped >= 0 && wrapped < 9) zone = 31;
    else if (wrapped >= 9 && wrapped < 21) zone = 33;
    else if (wrapped >= 21 && wrapped < 33) zone = 35;
    else if (wrapped >= 33 && wrapped < 42) zone = 37;
  }
  return Math.min(60, zone);
}

function utmDef(zone, south) {
  return `+proj=utm +zone=${zone}${south ? " +south" : ""} +datum=WGS84 +units=m +no_defs`;
}

/** UTM coordinates of a WGS84 point: {zone, hemisphere "N"|"S", easting, northing} (metres). */
export function toUtm(lat, lon) {
  const zone = utmZone(lat, lon);
  const south = lat < 0;
  const [easting, northing] = proj4("WGS84", utmDef(zone, south), [lon, lat]);
  return { zone, hemisphere: south ? "S" : "N", easting, northing };
}

/** The WGS84 point of UTM coordinates. */
export function fromUtm(zone, hemisphere, easting, northing) {
  const [lon, lat] = proj4(utmDef(zone, hemisphere === "S"), "WGS84", [easting, northing]);
  return { lat, lon };
}

/** "34S GH 44020 20901": MGRS at 1 m (digits 5 per axis), grouped for reading. */
export function toMgrs(lat, lon, digits = 5) {
  const text = mgrs.forward([lon, lat], digits);
  const m = /^(\d{1,2}[A-Z])([A-Z]{2})(\d*)$/.exec(text);
  if (!m) return text;
  const half = m[3].length / 2;
  return [m[1], m[2], m[3].slice(0, half), m[3].slice(half)].filter(Boolean).join(" ");
}

function dmsPart(value, positive, negative, degreeDigits) {
  const hemisphere = value >= 0 ? positive : negative;
  let total = Math.round(Math.abs(value) * 36000); // tenths of arc seconds
  const tenths = total % 600;
  total = (total - tenths) / 600;
  const minutes = total % 60;
  const degrees = (total - minutes) / 60;
  const d = String(degrees).padStart(degreeDigits, "0");
  const mm = String(minutes).padStart(2, "0");
  const ss = (tenths / 10).toFixed(1).padStart(4, "0");
  return `${d}\u00b0${mm}\u2032${ss}\u2033${hemisphere}`;
}

/** The text of a position in one of FORMATS. */
export function formatPosition(lat, lon, format = "dd") {
  if (!Number.isFinite(lat) || !Number.isFinite(lon)) return "";
  switch (format) {
    case "mgrs":
      return Math.abs(lat) <= 84 && lat >= -80 ? toMgrs(lat, lon) : formatPosition(lat, lon, "dms");
    case "utm": {
      if (lat > 84 || lat < -80) return formatPosition(lat, lon, "dms");
      const u = toUtm(lat, lon);
      return `${u.zone}${u.hemisphere} ${Math.floor(u.easting)} ${Math.floor(u.northing)}`;
    }
    case "dms":
      return `${dmsPart(lat, "N", "S", 2)} ${dmsPart(lon, "E", "W", 3)}`;
    default:
      return `${lat.toFixed(5)}, ${lon.toFixed(5)}`;
  }
}

const MGRS_RE = /^(\d{1,2})\s*([C-HJ-NP-X])\s*([A-HJ-NP-Z])\s*([A-HJ-NP-V])\s*(\d*)\s*(\d*)$/;
const UTM_RE = /^(\d{1,2})\s*([NS])\s+(\d+(?:\.\d+)?)\s*(?:m?E)?[\s,]+(\d+(?:\.\d+)?)\s*(?:m?N)?$/;
const DD_RE = /^([-+]?\d+(?:\.\d+)?)\s*[,;\s]\s*([-+]?\d+(?:\.\d+)?)$/;
const DMS_PART = String.raw`(\d+(?:\.\d+)?)\s*[°d:\s]\s*(?:(\d+(?:\.\d+)?)\s*['′m:\s]\s*)?(?:(\d+(?:\.\d+)?)\s*(?:["″s]|'')?\s*)?([NSEW])`;
const DMS_RE = new RegExp(`^${DMS_PART}[\\s,;]*${DMS_PART}$`);

function dmsValue(d, m, s, h) {
  const v = Number(d) + Number(m || 0) / 60 + Number(s || 0) / 3600;
  return h === "S" || h === "W" ? -v : v;
}

function inRange(lat, lon) {
  return Number.isFinite(lat) && Number.isFinite(lon) && Math.abs(lat) <= 90 && Math.abs(lon) <= 180;
}

/**
 * A position typed by a user: MGRS ("34SGH4402020901", "34S GH 44020 20901", shorter precisions), UTM
 * ("34N 744020 4220901"), decimal degrees ("38.103, 23.783", latitude first) or DMS ("38°06'10.8"N 23°46'58.8"E").
 * Returns {lat, lon, format} or null.
 */
export function parsePosition(input) {
  const text = String(input || "").trim().toUpperCase().replace(/\s+/g, " ");
  if (!text) return null;
  const mg = MGRS_RE.exec(text);
  if (mg) {
    const digits = mg[5] + mg[6];
    if (digits.length % 2 === 0 && digits.length <= 10 && Number(mg[1]) >= 1 && Number(mg[1]) <= 60) {
      try {
        const [lon, lat] = mgrs.toPoint(`${mg[1]}${mg[2]}${mg[3]}${mg[4]}${digits}`);
        if (inRange(lat, lon)) return { lat, lon, format: "mgrs" };
      } catch {
        return null;
      }
    }
    return null;
  }
  const ut = UTM_RE.exec(text);
  if (ut) {
    const zone = Number(ut[1]);
    if (zone < 1 || zone > 60) return null;
    const p = fromUtm(zone, ut[2], Number(ut[3]), Number(ut[4]));
    return inRange(p.lat, p.lon) ? { ...p, format: "utm" } : null;
  }
  const dd = DD_RE.exec(text);
  if (dd) {
    const lat = Number(dd[1]);
    const lon = Number(dd[2]);
    return inRange(lat, lon) ? { lat, lon, format: "dd" } : null;
  }
  const dms = DMS_RE.exec(text);
  if (dms) {
    const a = { v: dmsValue(dms[1], dms[2], dms[3], dms[4]), h: dms[4] };
    const b = { v: dmsValue(dms[5], dms[6], dms[7], dms[8]), h: dms[8] };
    const latPart = "NS".includes(a.h) ? a : b;
    const lonPart = latPart === a ? b : a;
    if (!"NS".includes(latPart.h) || !"EW".includes(lonPart.h)) return null;
    return inRange(latPart.v, lonPart.v) ? { lat: latPart.v, lon: lonPart.v, format: "dms" } : null;
  }
  return null;
}
