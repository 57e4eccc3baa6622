// Workstation settings: defaults, then the deployment's config.json, then what this browser saved.

import { Emitter } from "./emitter.js";

const KEY = "inus.settings";

export const DEFAULTS = {
  tileUrl: "",
  tileAttribution: "",
  tileMaxZoom: 19,
  mapCenter: null,
  mapZoom: 15,
  groundAltM: 0,
  footprintMaxRangeM: 3000,
  defaultHfovDeg: 60,
  videoDelayMs: 200,
  boxHoldMs: 450,
  boxLeadMs: 40,
  clockOffsetMs: 0,
  tracker: "CSRT",
  trackLabel: "unknown",
};

/** Map the deployment's config.json (snake_case) onto settings names. */
function fromConfig(cfg) {
  const out = {};
  const names = {
    tile_url: "tileUrl",
    tile_attribution: "tileAttribution",
    tile_max_zoom: "tileMaxZoom",
    map_center: "mapCenter",
    map_zoom: "mapZoom",
    ground_alt_m: "groundAltM",
    footprint_max_range_m: "footprintMaxRangeM",
    default_hfov_deg: "defaultHfovDeg",
    video_delay_ms: "videoDelayMs",
    box_hold_ms: "boxHoldMs",
    clock_offset_ms: "clockOffsetMs",
    tracker: "tracker",
  };
  for (const [k, v] of Object.entries(cfg || {})) if (names[k] && v !== null) out[names[k]] = v;
  return out;
}

export class Settings extends Emitter {
  constructor() {
    super();
    this.values = { ...DEFAULTS };
    this.deployment = {};
  }

  async load() {
    try {
      const res = await fetch("config.json", { cache: "no-store" });
      if (res.ok) this.deployment = fromConfig(await res.json());
    } catch {
      this.deployment = {};
    }
    let saved;
    try {
      saved = JSON.parse(localStorage.getItem(KEY) || "{}");
    } catch {
      saved = {};
    }
    const known = Object.fromEntries(Object.entries(saved).filter(([k]) => k in DEFAULTS));
    this.values = { ...DEFAULTS, ...this.deployment, ...known };
    return this.values;
  }

  get(name) {
    return this.values[name];
  }

  /** Change some settings, save them in this browser and tell listeners. */
  set(changes) {
    Object.assign(this.values, changes);
    const own = {};
    for (const [k, v] of Object.entries(this.values)) {
      const base = k in this.deployment ? this.deployment[k] : DEFAULTS[k];
      if (JSON.stringify(v) !== JSON.stringify(base)) own[k] = v;
    }
    localStorage.setItem(KEY, JSON.stringify(own));
    this.emit("change", changes);
  }

  reset() {
    localStorage.removeItem(KEY);
    this.values = { ...DEFAULTS, ...this.deployment };
    this.emit("change", this.values);
  }
}
