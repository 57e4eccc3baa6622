// The video player: WHEP video or a recorded clip (replay), the box overlay synced to frames by capture time,
// box drawing and clicks.

import { BoxTimeline } from "../core/timeline.js";
import { BoxLag } from "../core/boxlag.js";
import { contentRect, dragToBox, toDisplay, toImage } from "../core/scale.js";
import { backoff } from "../core/sse.js";
import { el, setText } from "../core/dom.js";
import { WhepSession } from "./whep.js";
import { clearClip, showClip } from "./playback.js";

const COLOURS = { person: "#ffb020", vehicle: "#3fb6ff", vessel: "#38e0b0", unknown: "#d0d6de" };
const TRACK_COLOUR = "#ff4f6d";
const DRAG_PX = 6;
const DELAY_STEP_MS = 100;
/** Replay's boxes: a clip's worth of fixes per object (30 s at 5 frames/s, with room). */
const REPLAY_BOXES = { horizonMs: Infinity, maxPerKey: 4000, maxKeys: 512 };

/** "12:03:45.120" (UTC) of epoch ms `t`: the replayed frame's capture time as the caption shows it. */
export function replayClock(t) {
  return new Date(t).toISOString().slice(11, 23);
}

/** The camera's WHEP endpoint on this origin: the back end proxies it to the ingest that serves the camera. */
export function whepPath(asset, camera) {
  return `/whep/${encodeURIComponent(asset)}/${encodeURIComponent(camera)}`;
}

export class Player {
  /**
   * `token()`: the session's bearer token, sent with the WHEP requests like every API call;
   * `onReplayFrame(captureMs)`: a replayed frame is shown; `onClipEnd()`: the replayed clip played to its end.
   */
  constructor(root, settings, { onBox, onPoint, onState, token, onReplayFrame, onClipEnd }) {
    this.settings = settings;
    this.token = token || (() => null);
    this.onBox = onBox;
    this.onPoint = onPoint;
    this.onState = onState || (() => {});
    this.onReplayFrame = onReplayFrame || (() => {});
    this.onClipEnd = onClipEnd || (() => {});
    this.video = el("video", { class: "video", attrs: { autoplay: true, muted: true, playsinline: true } });
    this.video.muted = true;
    // The canvas's fallback content names what is drawn on it (for assistive technology and automation).
    this.described = el("ul", { class: "overlay-items" });
    this.canvas = el("canvas", { class: "overlay", attrs: { "aria-label": "Boxes over the video" } }, this.described);
    this.caption = el("div", { class: "video-caption", text: "No camera selected" });
    this.root = el("div", { class: "player" }, this.video, this.canvas, this.caption);
    root.append(this.root);
    this.timeline = new BoxTimeline();
    this.replayBoxes = new BoxTimeline(REPLAY_BOXES);
    this.clip = null;
    this.clipReady = false;
    this.selecting = null;
    this.video.addEventListener("ended", () => {
      if (this.clip) this.onClipEnd();
    });
    this.lag = new BoxLag();
    this.delayMs = settings.get("videoDelayMs");
    this.current = null;
    this.session = null;
    this.failures = 0;
    this.retryTimer = null;
    this.frameMs = NaN;
    this.frameSeq = null;
    this.lastFrameAt = 0;
    this.canCommand = false;
    this.pointMode = false;
    this.drag = null;
    this.drawn = new Map();
    this.bindPointer();
    this.loop();
    settings.on("change", (c) => {
      if ("videoDelayMs" in c) this.adaptDelay(true);
    });
    new ResizeObserver(() => this.resize()).observe(this.root);
  }

  /** Show `asset`/`camera` (`info`: its CameraInfo with whep_url, width, height); null to stop. */
  select(asset, camera, info) {
    this.selecting = this.switchTo(asset, camera, info);
    return this.selecting;
  }

  async switchTo(asset, camera, info) {
    const key = asset ? `${asset}/${camera}` : null;
    if (this.current && this.current.key === key && this.session) {
      this.current.info = info;
      return;
    }
    await this.leave();
    this.endReplay();
    this.timeline.clear();
    this.lag.clear();
    this.delayMs = this.settings.get("videoDelayMs");
    this.current = key ? { key, asset, camera, info } : null;
    this.failures = 0;
    if (!key) {
      setText(this.caption, "No camera selected");
      return;
    }
    this.connect();
  }

  /** The camera's CameraInfo changed (stream state, frame size, the ingest's WHEP URL: reconnect through it). */
  updateInfo(info) {
    if (!this.current) return;
    const urlChanged = info.whep_url !== (this.current.info && this.current.info.whep_url);
    this.current.info = info;
    if (urlChanged && !this.clip) {
      this.leave().then(() => this.connect());
    }
  }

  async connect() {
    const cur = this.current;
    clearTimeout(this.retryTimer);
    if (!cur) return;
    if (!(cur.info && cur.info.whep_url)) {
      setText(this.caption, `${cur.key}: no live video endpoint`);
      this.onState(cur, "no-video");
      return;
    }
    setText(this.caption, `${cur.key}: connecting\u2026`);
    this.onState(cur, "connecting");
    const session = new WhepSession(new URL(whepPath(cur.asset, cur.camera), window.location.href).toString(), {
      delayMs: this.delayMs,
      token: this.token(),
      onState: (s) => {
        if (this.session !== session) return;
        if (s === "failed" || s === "disconnected" || s === "closed") this.retry(`connection ${s}`);
      },
    });
    this.session = session;
    try {
      const stream = await session.start();
      if (this.session !== session) return;
      this.video.srcObject = stream;
      this.failures = 0;
      setText(this.caption, cur.key);
      this.onState(cur, "playing");
      this.video.play().catch(() => {});
    } catch (err) {
      if (this.session === session) this.retry(err.message);
    }
  }

  retry(reason) {
    const cur = this.current;
    if (!cur) return;
    const delay = backoff(this.failures++, 1000, 20000);
    setText(this.caption, `${cur.key}: ${reason}; retrying in ${Math.round(delay / 1000)} s`);
    this.onState(cur, "retrying");
    const old = this.session;
    this.session = null;
    if (old) old.stop();
    clearTimeout(this.retryTimer);
    this.retryTimer = setTimeout(() => this.connect(), delay);
  }

  async leave() {
    clearTimeout(this.retryTimer);
    const old = this.session;
    this.session = null;
    this.video.srcObject = null;
    this.frameMs = NaN;
    if (old) await old.stop();
  }

  /** Whether a recorded clip is shown instead of live video. */
  get replaying() {
    return Boolean(this.clip);
  }

  /**
   * Replay: show `clip` (video/clips.js: {url, clock}) of the shown camera at capture time `atMs`, playing or
   * held on that frame; live video stops until `live()`. Rejects when the clip cannot be played.
   */
  async replayClip(clip, atMs, play) {
    await this.selecting; // a camera being switched to is shown first
    const cur = this.current;
    if (!cur) return;
    if (!this.clip) await this.leave();
    this.clip = clip;
    this.clipReady = false;
    this.frameMs = atMs;
    setText(this.caption, `REPLAY ${cur.key}: loading\u2026`);
    this.video.dataset.clipStart = new Date(clip.clock.startMs).toISOString();
    this.root.classList.add("replay");
    this.onState(cur, "replay");
    await showClip(this.video, clip, atMs, play);
    if (this.clip !== clip) return;
    this.clipReady = true;
    this.replayFrame(clip.clock.captureMs(this.video.currentTime));
  }

  /** Boxes of the replayed range: `entries` [{key, captureMs, item}] as `addBox` takes them. */
  setReplayBoxes(entries) {
    this.replayBoxes.clear();
    for (const e of entries) this.replayBoxes.add(e.key, e.captureMs, e.item);
  }

  /** Play or hold the replayed clip. */
  setPlaying(play) {
    if (!this.clip) return;
    if (play) this.video.play().catch(() => {});
    else this.video.pause();
  }

  get paused() {
    return this.video.paused;
  }

  /** Back to the live video of the shown camera. */
  async live() {
    if (!this.clip) return;
    this.endReplay();
    this.timeline.clear();
    this.failures = 0;
    await this.connect();
  }

  endReplay() {
    if (!this.clip) return;
    this.clip = null;
    clearClip(this.video);
    delete this.video.dataset.clipStart;
    delete this.caption.dataset.captureTime;
    this.replayBoxes.clear();
    this.root.classList.remove("replay");
  }

  /** A replayed frame captured at `t` is on screen: caption, boxes, and the controller told. */
  replayFrame(t) {
    this.frameMs = t;
    this.lastFrameAt = performance.now();
    setText(this.caption, `REPLAY ${this.current.key} ${replayClock(t)}`);
    this.caption.dataset.captureTime = new Date(t).toISOString();
    this.draw(t);
    this.onReplayFrame(t);
  }

  /**
   * Boxes of one frame of the shown camera under `key` ("det:<detector>" or "track:<id>"):
   * item = {kind, seq, boxes: [{box, label, text}]}, or null to hide the key from `captureMs` on.
   */
  addBox(asset, camera, key, captureMs, item) {
    if (!this.current || this.current.asset !== asset || this.current.camera !== camera) return;
    this.timeline.add(key, captureMs, item);
    if (item) {
      this.lag.add(captureMs, Date.now() + this.settings.get("clockOffsetMs"));
      this.adaptDelay(false);
    }
  }

  /**
   * Hold the video as long as the boxes take to arrive (at least the configured video delay), so each box
   * is in before its frame shows; changed in steps of DELAY_STEP_MS, or at once when `force`d.
   */
  adaptDelay(force) {
    const wanted = this.lag.delayFor(this.settings.get("videoDelayMs"));
    if (!force && Math.abs(wanted - this.delayMs) < DELAY_STEP_MS) return;
    this.delayMs = wanted;
    if (this.session) this.session.setDelay(wanted);
  }

  setCommand(allowed) {
    this.canCommand = allowed;
    this.root.classList.toggle("readonly", !allowed);
  }

  /** Point mode on or off (never on for a user who may not command); returns whether it is on. */
  setPointMode(on) {
    this.pointMode = on && this.canCommand;
    this.root.classList.toggle("point-mode", this.pointMode);
    return this.pointMode;
  }

  /** Drop a box being drawn (Escape). */
  cancelDrag() {
    this.drag = null;
  }

  /** Size of the camera image that boxes are in (CameraInfo), else the decoded video size. */
  frameSize() {
    const info = this.current && this.current.info;
    if (info && info.width && info.height) return { w: info.width, h: info.height };
    return { w: this.video.videoWidth || 1280, h: this.video.videoHeight || 720 };
  }

  rect() {
    const f = this.frameSize();
    const pw = this.video.videoWidth || f.w;
    const ph = this.video.videoHeight || f.h;
    return contentRect(this.canvas.clientWidth, this.canvas.clientHeight, pw, ph);
  }

  resize() {
    const dpr = window.devicePixelRatio || 1;
    this.canvas.width = Math.round(this.canvas.clientWidth * dpr);
    this.canvas.height = Math.round(this.canvas.clientHeight * dpr);
  }

  bindPointer() {
    const pos = (ev) => {
      const r = this.canvas.getBoundingClientRect();
      return { x: ev.clientX - r.left, y: ev.clientY - r.top };
    };
    this.canvas.addEventListener("pointerdown", (ev) => {
      if (!this.canCommand || !this.current || this.clip || ev.button !== 0) return;
      this.canvas.setPointerCapture(ev.pointerId);
      this.drag = { a: pos(ev), b: pos(ev) };
    });
    this.canvas.addEventListener("pointermove", (ev) => {
      if (this.drag) this.drag.b = pos(ev);
    });
    this.canvas.addEventListener("pointerup", (ev) => {
      const drag = this.drag;
      this.drag = null;
      if (!drag || !this.current) return;
      drag.b = pos(ev);
      const f = this.frameSize();
      const rect = this.rect();
      const moved = Math.hypot(drag.b.x - drag.a.x, drag.b.y - drag.a.y);
      if (moved >= DRAG_PX) {
        const box = dragToBox(drag.a, drag.b, rect, f.w, f.h);
        if (box) this.onBox(this.current, box, this.frameSeq);
      } else if (this.pointMode) {
        const p = toImage(drag.a.x, drag.a.y, rect, f.w, f.h);
        this.onPoint(this.current, { u: p.u, v: p.v, frame_seq: this.frameSeq });
      }
    });
    this.canvas.addEventListener("pointercancel", () => {
      this.drag = null;
    });
  }

  /**
   * The capture time (epoch ms) of the frame on screen. Chromium gives remote WebRTC frames a
   * `captureTime` (sender clock mapped to ours through RTCP sender reports); without it the frame is
   * taken as captured when it was received, less nothing (loopback) plus the configured clock offset.
   */
  frameTime(now, metadata) {
    const offset = this.settings.get("clockOffsetMs");
    if (metadata && typeof metadata.captureTime === "number" && metadata.captureTime > 0) {
      return performance.timeOrigin + metadata.captureTime + offset;
    }
    if (metadata && typeof metadata.receiveTime === "number" && metadata.receiveTime > 0) {
      return performance.timeOrigin + metadata.receiveTime + offset;
    }
    return Date.now() - this.delayMs + offset;
  }

  loop() {
    const onFrame = (now, metadata) => {
      this.video.requestVideoFrameCallback(onFrame);
      if (this.clip) {
        if (this.clipReady) this.replayFrame(this.clip.clock.captureMs(metadata.mediaTime));
        return;
      }
      this.frameMs = this.frameTime(now, metadata);
      this.lastFrameAt = performance.now();
      this.draw(this.frameMs);
    };
    if ("requestVideoFrameCallback" in HTMLVideoElement.prototype) this.video.requestVideoFrameCallback(onFrame);
    const tick = () => {
      // no frame for a while (no video, or a stalled stream): draw against the wall clock so boxes still show;
      // a replay held on a frame keeps that frame's boxes
      if (this.clip) this.draw(this.frameMs);
      else if (performance.now() - this.lastFrameAt > 500) this.draw(Date.now() - this.delayMs);
      else if (this.drag) this.draw(this.frameMs);
      this.timeline.prune(Date.now());
      requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  }

  draw(frameMs) {
    const ctx = this.canvas.getContext("2d");
    const dpr = window.devicePixelRatio || 1;
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, this.canvas.width, this.canvas.height);
    if (!this.current) {
      this.describe([]);
      return;
    }
    const f = this.frameSize();
    const rect = this.rect();
    const hold = this.settings.get("boxHoldMs");
    const shown = [];
    let seq = null;
    const boxes = this.clip ? this.replayBoxes : this.timeline;
    for (const e of boxes.at(frameMs, hold, this.settings.get("boxLeadMs"))) {
      const track = e.item.kind === "track";
      for (const b of e.item.boxes) {
        const d = toDisplay(b.box, rect, f.w, f.h);
        ctx.lineWidth = track ? 3 : 2;
        ctx.strokeStyle = track ? TRACK_COLOUR : COLOURS[b.label] || COLOURS.unknown;
        ctx.strokeRect(d.x, d.y, d.w, d.h);
        ctx.font = "12px sans-serif";
        ctx.fillStyle = ctx.strokeStyle;
        ctx.fillText(b.text, d.x + 2, Math.max(12, d.y - 4));
      }
      if (typeof e.item.seq === "number") seq = Math.max(seq ?? 0, e.item.seq);
      shown.push(e);
    }
    this.describe(shown);
    this.frameSeq = seq;
    if (this.drag) {
      const { a, b } = this.drag;
      ctx.setLineDash([6, 4]);
      ctx.lineWidth = 2;
      ctx.strokeStyle = "#ffffff";
      ctx.strokeRect(Math.min(a.x, b.x), Math.min(a.y, b.y), Math.abs(b.x - a.x), Math.abs(b.y - a.y));
      ctx.setLineDash([]);
    }
  }

  /**
   * Keep the canvas's fallback list in step with the boxes drawn (`shown`: timeline entries): one item per
   * key, carrying the key and the capture time of the boxes on screen; changed only when they change.
   */
  describe(shown) {
    const keys = new Set();
    for (const e of shown) {
      keys.add(e.key);
      let d = this.drawn.get(e.key);
      if (!d) {
        d = { li: el("li", { dataset: { id: e.key } }), captureMs: NaN };
        this.drawn.set(e.key, d);
        this.described.append(d.li);
      }
      if (d.captureMs !== e.captureMs) {
        d.captureMs = e.captureMs;
        d.li.dataset.captureTime = new Date(e.captureMs).toISOString();
        setText(d.li, e.item.boxes.map((b) => b.text).join("; "));
      }
    }
    for (const [key, d] of this.drawn) {
      if (keys.has(key)) continue;
      d.li.remove();
      this.drawn.delete(key);
    }
  }
}
