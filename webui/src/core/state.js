// What the workstation knows: assets, objects (events), tracks, obstacles, alerts; every list capped.

import { Emitter } from "./emitter.js";
import { ms } from "./format.js";

export const LIMITS = {
  objects: 500,
  trajectoryPoints: 300,
  tracks: 200,
  obstacles: 1000,
  alerts: 200,
};

/** Drop the oldest entries of an insertion-ordered Map beyond `max`; `onDrop(value)` for each. */
function cap(map, max, onDrop) {
  while (map.size > max) {
    const [key, value] = map.entries().next().value;
    map.delete(key);
    if (onDrop) onDrop(value, key);
  }
}

/** The fix-like view of an object event, for an object known only from its event. */
function eventFix(ev) {
  return {
    object_id: ev.object_id,
    asset: ev.asset,
    camera: ev.camera,
    source: "detection",
    tracked: true,
    label: ev.label,
    score: ev.best_score,
    capture_time: ev.last_seen,
    position: ev.position,
    uncertainty: { ce90_m: ev.ce90_m, le90_m: ev.le90_m },
    speed_mps: ev.speed_mps,
    heading_deg: ev.heading_deg,
  };
}

export class State extends Emitter {
  constructor() {
    super();
    this.assets = new Map();
    this.objects = new Map();
    this.tracks = new Map();
    this.obstacles = new Map();
    this.alerts = new Map();
    this.zones = new Map();
  }

  asset(name) {
    let a = this.assets.get(name);
    if (!a) {
      a = { name, status: null, telemetry: null, lastTelemetryMs: NaN, lastStatusMs: NaN };
      this.assets.set(name, a);
    }
    return a;
  }

  /**
   * An AssetStatus from the stream (`live`), or an AssetItem from the REST snapshot. Live statuses apply
   * in arrival order: a last will is written when its client connects, so it is always older than the
   * online statuses sent after it, yet it is the newest news. A snapshot only fills in assets not yet heard.
   */
  applyAsset(item, live = false) {
    const a = this.asset(item.asset);
    const time = ms(item.status_time || item.timestamp);
    if (item.state && (live || !a.status)) {
      a.status = {
        kind: item.kind,
        state: item.state,
        cameras: item.cameras || [],
        lidars: item.lidars || [],
        reason: item.reason || null,
        last_telemetry: item.last_telemetry || null,
      };
      a.lastStatusMs = time;
    }
    if (item.telemetry) this.applyTelemetry(item.telemetry, false);
    this.emit("asset", a);
  }

  applyTelemetry(sample, notify = true) {
    const a = this.asset(sample.asset);
    const t = ms(sample.sample_time);
    if (t < a.lastTelemetryMs) return;
    a.telemetry = sample;
    a.lastTelemetryMs = t;
    if (notify) this.emit("asset", a);
  }

  /**
   * A LocalizedObject: one entry per object id (unique across cameras, assets and tracker restarts), moved
   * to the newest end, with its trajectory. A fix of no track (a detection no tracker confirmed) is no
   * object: it is left, and null returned.
   */
  applyLocalized(fix) {
    if (!fix.tracked && fix.source !== "track") return null;
    const key = fix.object_id;
    const t = ms(fix.capture_time);
    let o = this.objects.get(key);
    if (o && t < o.lastMs) return o;
    if (o) {
      this.objects.delete(key);
    } else {
      o = { id: key, first: fix, firstMs: t, points: [], count: 0 };
    }
    o.fix = fix;
    o.lastMs = t;
    if (o.event && t > ms(o.event.last_seen)) o.ended = false;
    o.count += 1;
    o.points.push([fix.position.lat, fix.position.lon, t]);
    if (o.points.length > LIMITS.trajectoryPoints) o.points.splice(0, o.points.length - LIMITS.trajectoryPoints);
    this.objects.set(key, o);
    cap(this.objects, LIMITS.objects, (old) => this.emit("object-removed", old));
    this.emit("object", o);
    return o;
  }

  /**
   * An ObjectEvent (the back end's lifecycle: new, update, end) for the object of the same id: its first and
   * last seen, phase, fixes and motion. An object not heard of yet (REST catch-up) starts from the event.
   */
  applyObjectEvent(ev) {
    const key = ev.object_id;
    const t = ms(ev.last_seen);
    let o = this.objects.get(key);
    if (o && o.event && ms(o.event.last_seen) > t) return o;
    if (!o) {
      o = { id: key, first: null, firstMs: ms(ev.first_seen), points: [], count: 0, lastMs: t, fix: eventFix(ev) };
      o.points = ev.trajectory.map((p) => [p.lat, p.lon, ms(p.time)]);
      this.objects.set(key, o);
      cap(this.objects, LIMITS.objects, (old) => this.emit("object-removed", old));
    }
    o.event = ev;
    o.ended = ev.phase === "end";
    this.emit("object", o);
    return o;
  }

  /** A TrackUpdate or a TrackItem. */
  applyTrack(update) {
    const id = update.track_id;
    let tr = this.tracks.get(id);
    if (tr) this.tracks.delete(id);
    else tr = { id };
    tr.asset = update.frame ? update.frame.asset : update.asset;
    tr.camera = update.frame ? update.frame.camera : update.camera;
    tr.state = update.state;
    tr.tracker = update.tracker;
    tr.label = update.label;
    tr.box = update.box || null;
    tr.updatedMs = update.frame ? ms(update.frame.capture_time) : ms(update.last_seen);
    this.tracks.set(id, tr);
    cap(this.tracks, LIMITS.tracks, (old) => this.emit("track-removed", old));
    this.emit("track", tr, update);
    return tr;
  }

  applyObstacle(item) {
    const key = `${item.group}:${item.obstacle_id}`;
    const prev = this.obstacles.get(key);
    if (prev && ms(prev.capture_time) > ms(item.capture_time)) return;
    this.obstacles.delete(key);
    this.obstacles.set(key, item);
    cap(this.obstacles, LIMITS.obstacles, (old, k) => this.emit("obstacle-removed", old, k));
    this.emit("obstacle", item, key);
  }

  applyAlert(alert) {
    this.alerts.delete(alert.id);
    this.alerts.set(alert.id, alert);
    cap(this.alerts, LIMITS.alerts);
    this.emit("alert", alert);
  }

  applyZone(zone) {
    this.zones.set(zone.id, zone);
    this.emit("zone", zone);
  }

  removeZone(id) {
    this.zones.delete(id);
    this.emit("zone-removed", id);
  }

  /** The asset called `name`, or undefined (unlike `asset()`, which creates it). */
  getAsset(name) {
    return this.assets.get(name);
  }

  /** Every known asset, in the order first heard. */
  allAssets() {
    return [...this.assets.values()];
  }

  /** The object (event) `id` with its newest fix and trajectory, or undefined. */
  getObject(id) {
    return this.objects.get(id);
  }

  /** The most recently updated track of `asset`/`camera` that is not stopped, or null. */
  newestLiveTrack(asset, camera) {
    let newest = null;
    for (const t of this.tracks.values()) {
      if (t.asset === asset && t.camera === camera && t.state !== "stopped") newest = t;
    }
    return newest;
  }

  /** Cameras of every asset as {asset, camera, info}. */
  cameras() {
    const out = [];
    for (const a of this.assets.values()) {
      for (const info of (a.status && a.status.cameras) || []) out.push({ asset: a.name, camera: info.camera, info });
    }
    return out;
  }

  camera(asset, camera) {
    const a = this.assets.get(asset);
    if (!a || !a.status) return null;
    return a.status.cameras.find((c) => c.camera === camera) || null;
  }
}
