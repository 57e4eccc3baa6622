// What the status bar says about the back end, the user, assets, tracks, video, alerts and commands.

import { assetHealth } from "../ui/assetlist.js";

/** How long a stopped track's box stays in the status bar (ms). */
export const TRACK_GONE_MS = 30000;

/** Level and text of an asset's box: red when offline or one of its cameras' streams stalled or failed. */
export function assetLine(a, now = Date.now()) {
  const h = assetHealth(a, now);
  const level = h === "online" ? "ok" : h === "offline" ? "alert" : "info";
  const stalled = ((a.status && a.status.cameras) || []).filter((c) => c.stream === "stalled" || c.stream === "failed");
  const text = stalled.length && h === "online" ? `${a.name}: video ${stalled[0].stream}` : `${a.name}: ${h}`;
  return { level: level === "alert" || stalled.length > 0 ? "alert" : level, text };
}

const RECORDING_WORDS = { recording: "recording", paused: "paused", disk_low: "disk low", error: "error" };
const RECORDING_LEVEL = { recording: "ok", paused: "warn", disk_low: "alert", error: "alert" };
const RECORDING_RANK = { recording: 0, paused: 1, error: 2, disk_low: 3 };

/** Level, text and tooltip of an asset's recording box (null when none of its cameras is recorded): green while
 * every recorded camera records, amber when one is paused, red when one stopped (disk low, error); the text names
 * the worst camera, the tooltip every one with why. */
export function recordingLine(a) {
  const cameras = ((a.status && a.status.cameras) || []).filter((c) => c.recording);
  if (!cameras.length) return null;
  const worst = cameras.reduce((w, c) => (RECORDING_RANK[c.recording] > RECORDING_RANK[w.recording] ? c : w));
  const word = RECORDING_WORDS[worst.recording] || worst.recording;
  const text = cameras.length === 1 ? `Rec ${a.name}: ${word}` : `Rec ${a.name}/${worst.camera}: ${word}`;
  const title = cameras
    .map((c) => `${c.camera}: ${RECORDING_WORDS[c.recording] || c.recording}${c.recording_detail ? ` (${c.recording_detail})` : ""}`)
    .join("\n");
  return { level: RECORDING_LEVEL[worst.recording] || "info", text, title };
}

/** Level and text of the live stream's state ("open", "retrying" after `delayMs`, "closed", ...). */
export function streamLine(s, delayMs) {
  const level = s === "open" ? "ok" : s === "closed" ? "info" : "alert";
  if (s === "open") return { level, text: "Back end" };
  if (s === "retrying") return { level, text: `Back end: retry in ${Math.round(delayMs / 1000)} s` };
  return { level, text: `Back end: ${s}` };
}

/** Level and text of the pipeline's lag (GET /services/status): amber while work is being dropped as stale
 * (the count grew since `previousDropped`), green otherwise. */
export function lagLine(summary, previousDropped) {
  const lag = summary.lag_s === null ? "–" : `${summary.lag_s.toFixed(1)} s`;
  const dropped = summary.dropped_stale;
  const text = dropped ? `Lag ${lag}, ${dropped} stale dropped` : `Lag ${lag}`;
  const title = summary.items
    .map((i) => `${i.service}/${i.instance}: ${i.dropped_stale} dropped, budget ${i.budget_s} s`)
    .join("\n");
  return { level: dropped > (previousDropped ?? 0) ? "warn" : "ok", text, title };
}

export class StatusReport {
  /** `bar`: the StatusBar the lines go to. */
  constructor(bar) {
    this.bar = bar;
    this.trackTimers = new Map();
    this.dropped = undefined;
  }

  /** The services' counters: lag and what they dropped as stale. */
  lag(summary) {
    const { level, text, title } = lagLine(summary, this.dropped);
    this.dropped = summary.dropped_stale;
    this.bar.set("lag", level, text, title);
  }

  asset(a) {
    const { level, text } = assetLine(a);
    this.bar.set(`asset:${a.name}`, level, text, (a.status && a.status.reason) || "");
    const rec = recordingLine(a);
    if (rec) this.bar.set(`rec:${a.name}`, rec.level, rec.text, rec.title);
    else if (this.bar.remove) this.bar.remove(`rec:${a.name}`);
  }

  /** A track's state; a stopped track's box goes after TRACK_GONE_MS. */
  track(t) {
    const key = `track:${t.id}`;
    const level = t.state === "lost" ? "alert" : t.state === "stopped" ? "info" : "ok";
    this.bar.set(key, level, `Track ${t.id}: ${t.state}`, `${t.asset}/${t.camera} ${t.tracker || ""}`);
    clearTimeout(this.trackTimers.get(t.id));
    this.trackTimers.delete(t.id);
    if (t.state === "stopped") {
      this.trackTimers.set(t.id, setTimeout(() => this.trackGone(t), TRACK_GONE_MS));
    }
  }

  trackGone(t) {
    clearTimeout(this.trackTimers.get(t.id));
    this.trackTimers.delete(t.id);
    this.bar.remove(`track:${t.id}`);
  }

  stream(s, delayMs) {
    const { level, text } = streamLine(s, delayMs);
    this.bar.set("backend", level, text);
  }

  /** The player's state for camera `key`: "playing", "retrying", "connecting", "no-video". */
  video(key, s) {
    this.bar.set("video", s === "playing" ? "ok" : s === "retrying" ? "alert" : "info", `Video ${key}: ${s}`);
  }

  /** Replay of camera `key` at capture time `t` (the video box says REPLAY and the time); null: live again. */
  replay(key, t) {
    if (t === null) return;
    this.bar.set("video", "warn", `Video ${key}: REPLAY ${new Date(t).toISOString().slice(11, 19)} UTC`);
  }

  alerts(open) {
    this.bar.set("alerts", open ? "alert" : "ok", open ? `${open} alert${open > 1 ? "s" : ""}` : "No alerts");
  }

  user(u) {
    this.bar.set("user", "info", `${u.username}: ${u.role}`);
  }

  command(level, text, detail) {
    this.bar.set("command", level, text, detail);
  }
}
