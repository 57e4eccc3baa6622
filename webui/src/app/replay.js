// Replay of a camera's recording: what the timeline shows (recorded spans, objects, alerts, commands), the clips
// played from a chosen time (the next one fetched before this one ends), their boxes over the video and their
// objects on the map, and back to live.

import { ms } from "../core/format.js";
import {
  clipRange, nextClipRange, objectPaths, playableFrom, prefetchDue, recordedSpans,
} from "../core/replaytime.js";
import { recordingsPath } from "../video/clips.js";
import { fixItem } from "./boxes.js";

/** Replay from an event starts this long before the object was first seen (ms), and shows the first-seen frame. */
export const EVENT_LEAD_MS = 3000;
/** Length of each clip fetched (ms); the first from a chosen time is shorter, so its frame shows sooner. */
export const CLIP_MS = 30e3;
export const FIRST_CLIP_MS = 5e3;
/** The boxes of a clip are fetched from this long before its start, as it begins at the keyframe before (ms). */
const KEYFRAME_MS = 10e3;
/** The next clip is fetched when the frame shown is this close to the clip's end (ms). */
export const PREFETCH_MS = 10e3;
const MARKS_LIMIT = 200;
const FIX_PAGES = 5;
const REFRESH_MS = 5000;
const iso = (t) => new Date(t).toISOString();

export class ReplayControl {
  /**
   * `api`, `state`: the REST client and the store; `clips`: a ClipLoader; `player`, `bar` (ReplayBar),
   * `layer` (map ReplayLayer); `camera()`: the camera shown ({asset, camera}) or null; `watch(key)`: show a
   * camera; `onReplay(key, t)`: the moment replayed (null when live again); `onError(text)`.
   */
  constructor({ api, state, clips, player, bar, layer, camera, watch, onReplay, onError }) {
    Object.assign(this, { api, state, clips, player, bar, layer, camera, watch, onReplay, onError });
    this.enabled = false;
    this.clip = null;
    this.next = null;
    this.loadingNext = null;
    this.generation = 0;
    this.spans = [];
    this.timer = null;
  }

  /** Whether the back end records (its recordings routes exist); starts the timeline's refresh. */
  enable() {
    this.enabled = this.api.has("/recordings/{asset}/{camera}");
    clearInterval(this.timer);
    if (this.enabled) {
      this.timer = setInterval(() => this.tick(), REFRESH_MS);
      this.refresh();
    }
    return this.enabled;
  }

  disable() {
    clearInterval(this.timer);
    this.enabled = false;
    this.generation++;
    this.drop();
  }

  get replaying() {
    return this.player.replaying;
  }

  tick() {
    this.bar.follow(Date.now());
    this.refresh();
  }

  /** The camera shown changed: replay (if any) ended with it; load its timeline. */
  cameraChanged() {
    this.generation++; // a clip still loading was of the camera before
    this.drop();
    this.bar.setMode(false, false);
    this.layer.clear();
    this.refresh();
  }

  /** Load the timeline of the visible window: recorded spans and the marks of the camera shown. */
  async refresh() {
    const cam = this.camera();
    if (!this.enabled || !cam) {
      this.bar.setData([], []);
      return;
    }
    const { startMs, endMs } = this.bar.window;
    const range = { start: iso(startMs), end: iso(Math.max(endMs, startMs + 1)) };
    const quiet = (p) => p.catch(() => null);
    const [segments, objects, alerts, commands] = await Promise.all([
      quiet(this.api.get(recordingsPath(cam.asset, cam.camera), range)),
      quiet(this.api.get("/objects", { asset: cam.asset, camera: cam.camera, start: range.start, limit: MARKS_LIMIT })),
      this.api.has("/alerts") ? quiet(this.api.get("/alerts", { ...range, limit: MARKS_LIMIT })) : null,
      quiet(this.api.get("/commands", { asset: cam.asset, camera: cam.camera, ...range, limit: MARKS_LIMIT })),
    ]);
    const shown = this.camera();
    if (!shown || shown.asset !== cam.asset || shown.camera !== cam.camera) return;
    this.spans = recordedSpans((segments && segments.items) || [], startMs, endMs);
    const marks = [];
    for (const o of (objects && objects.items) || []) {
      marks.push({ kind: "object", t: ms(o.first_seen), id: o.object_id, text: `${o.label} ${o.object_id}` });
    }
    for (const a of (alerts && alerts.items) || []) {
      if (!a.asset || a.asset === cam.asset) marks.push({ kind: "alert", t: ms(a.raised_at), id: a.id, text: a.message });
    }
    for (const c of (commands && commands.items) || []) {
      marks.push({ kind: "command", t: ms(c.issued_at), id: c.id, text: `${c.kind} by ${c.issued_by}: ${c.status}` });
    }
    this.bar.setData(this.spans, marks);
  }

  /** Replay object `id` (an event row): its camera, from a few seconds before it was first seen, held on that frame. */
  async replayObject(id) {
    const o = this.state.getObject(id);
    if (!o || !this.enabled) return;
    const first = o.event ? ms(o.event.first_seen) : o.firstMs;
    const key = `${o.fix.asset}/${o.fix.camera}`;
    const cam = this.camera();
    if (!cam || `${cam.asset}/${cam.camera}` !== key) this.watch(key);
    await this.seek(first, { play: false, leadMs: EVENT_LEAD_MS });
  }

  /**
   * Replay the camera shown from `t` (a gap: from the next recorded time): fetch the clip from `leadMs` before,
   * show the frame at `t`, playing or held (`play`).
   */
  async seek(t, { play = true, leadMs = 0 } = {}) {
    const cam = this.camera();
    if (!cam || !this.enabled) return;
    const at = this.spans.length ? playableFrom(this.spans, t) ?? t : t;
    const gen = ++this.generation;
    this.bar.setCursor(at);
    try {
      const clip = await this.load(cam, clipRange(at, { lengthMs: FIRST_CLIP_MS, leadMs }));
      if (gen !== this.generation) {
        this.clips.release(clip);
        return;
      }
      this.drop();
      this.clip = clip;
      this.layer.setPaths(clip.paths);
      this.player.setReplayBoxes(clip.boxes);
      await this.player.replayClip(clip, Math.max(at, clip.clock.startMs), play);
      this.bar.setMode(true, play);
    } catch (err) {
      if (gen === this.generation) this.onError(`Replay: ${err.message}`);
    }
  }

  /** A clip of `cam` for `range` with its boxes (stored fixes) and its objects' paths, fetched together. */
  async load(cam, range) {
    const from = range.startMs - KEYFRAME_MS;
    const [clip, boxes, paths] = await Promise.all([
      this.clips.fetch(cam.asset, cam.camera, range.startMs, range.endMs),
      this.fixes(cam, from, range.endMs).catch(() => []),
      this.api.get(recordingsPath(cam.asset, cam.camera, "objects"), { start: iso(from), end: iso(range.endMs) })
        .then(objectPaths, () => []),
    ]);
    return Object.assign(clip, { cam, boxes, paths });
  }

  /** Overlay entries of the stored fixes of `cam` in [from, to), oldest first (a few pages at most). */
  async fixes(cam, from, to) {
    const out = [];
    let cursor;
    for (let page = 0; page < FIX_PAGES; page++) {
      const res = await this.api.get("/events", {
        asset: cam.asset, camera: cam.camera, start: iso(from), end: iso(to), sort: "time", limit: 1000, cursor,
      });
      for (const f of res.items) out.push(fixItem(f));
      cursor = res.next_cursor;
      if (!cursor) break;
    }
    return out;
  }

  /** A replayed frame captured at `t` is shown: timeline, map, the next clip fetched in time. */
  frame(t) {
    this.bar.setCursor(t);
    this.layer.at(t);
    this.onReplay(this.clip ? `${this.clip.cam.asset}/${this.clip.cam.camera}` : "", t);
    const clip = this.clip;
    // only while it plays: a replay held on a frame needs no more, and a fetch would slow the officer's next seek
    if (clip && !this.player.paused && !this.next && !this.loadingNext && prefetchDue(t, clip.endMs, PREFETCH_MS)) {
      const gen = this.generation;
      this.loadingNext = this.load(clip.cam, nextClipRange(clip.endMs, CLIP_MS)).then(
        (next) => {
          if (gen === this.generation && this.clip === clip) this.next = next;
          else this.clips.release(next);
        },
        () => {}, // nothing recorded after it yet: the replay stops at the clip's end
      ).finally(() => {
        this.loadingNext = null;
      });
    }
  }

  /** The clip played to its end: go on with the next one from the frame after the last shown. */
  async clipEnded() {
    if (this.loadingNext) await this.loadingNext;
    const next = this.next;
    const last = this.player.frameMs;
    if (!next) {
      this.bar.setMode(true, false);
      this.onError("Replay: the end of the recording");
      return;
    }
    const old = this.clip;
    this.clip = next;
    this.next = null;
    this.layer.setPaths(next.paths);
    this.player.setReplayBoxes(next.boxes);
    try {
      await this.player.replayClip(next, Math.max(next.clock.startMs, last + 1), true);
    } finally {
      this.clips.release(old);
    }
  }

  /** Play or hold. */
  setPlaying(play) {
    this.player.setPlaying(play);
    this.bar.setMode(this.replaying, play);
  }

  /** Back to the live video in one click. */
  async live() {
    this.generation++;
    this.drop();
    this.layer.clear();
    this.bar.setMode(false, false);
    this.onReplay(null, null);
    await this.player.live();
  }

  /** Forget the clips held. */
  drop() {
    this.clips.release(this.clip);
    this.clips.release(this.next);
    this.clip = null;
    this.next = null;
  }
}
