// The replay bar under the video: Live and Play/Pause buttons, the timeline of the camera's recorded spans with
// marks for its objects, alerts and commands, and the moment shown. Click or drag on it to replay from a time;
// the wheel or the -/+ buttons zoom, the arrows scroll the window.

import { el, setText } from "../core/dom.js";
import { clock } from "../core/format.js";
import { TimeWindow } from "../core/replaytime.js";

export const DEFAULT_SPAN_MS = 10 * 60e3;
const ZOOM_STEP = 2;

export class ReplayBar {
  /**
   * `onSeek(ms)`: replay from that time; `onLive()`: back to live; `onPlay(play)`: play or hold the replay;
   * `onWindow()`: the visible window moved or zoomed (load its data).
   */
  constructor(root, { onSeek, onLive, onPlay, onWindow }) {
    this.onSeek = onSeek;
    this.onWindow = onWindow;
    this.window = new TimeWindow(Date.now(), DEFAULT_SPAN_MS);
    this.following = true;
    this.cursorMs = null;
    this.liveButton = el("button", { class: "replay-live", text: "Live", attrs: { type: "button", id: "replay-live",
      title: "Back to the live video" }, on: { click: () => onLive() } });
    this.playButton = el("button", { class: "replay-play", text: "Pause", attrs: { type: "button", id: "replay-play" },
      on: { click: () => onPlay(this.playButton.dataset.state !== "playing") } });
    const button = (text, title, fn) => el("button", { text, attrs: { type: "button", title }, on: { click: fn } });
    this.range = el("span", { class: "replay-range" });
    this.mode = el("span", { class: "replay-mode", text: "LIVE" });
    this.spans = el("div", { class: "tl-spans" });
    this.marks = el("div", { class: "tl-marks" });
    this.cursor = el("div", { class: "tl-cursor", attrs: { hidden: true } });
    this.preview = el("div", { class: "tl-preview", attrs: { hidden: true } });
    this.bar = el("div", { class: "timeline", attrs: { id: "timeline", role: "slider", "aria-label": "Recording timeline",
      tabindex: "0" } }, this.spans, this.marks, this.cursor, this.preview);
    root.append(el("div", { class: "replay-bar" },
      el("div", { class: "replay-controls" }, this.mode, this.liveButton, this.playButton,
        button("\u2212", "Zoom out", () => this.zoom(ZOOM_STEP)), button("+", "Zoom in", () => this.zoom(1 / ZOOM_STEP)),
        button("\u25c0", "Earlier", () => this.scroll(-0.5)), button("\u25b6", "Later", () => this.scroll(0.5)),
        this.range),
      this.bar));
    this.setMode(false, false);
    this.bindPointer();
  }

  get width() {
    return this.bar.clientWidth || 1;
  }

  /** Live (`replaying` false) or replay, and whether the replay plays. */
  setMode(replaying, playing) {
    this.liveButton.hidden = !replaying;
    this.playButton.hidden = !replaying;
    this.playButton.dataset.state = playing ? "playing" : "paused";
    setText(this.playButton, playing ? "Pause" : "Play");
    setText(this.mode, replaying ? "REPLAY" : "LIVE");
    this.mode.classList.toggle("replaying", replaying);
    if (!replaying) {
      this.following = true;
      this.setCursor(null);
    }
  }

  /** In live mode the window ends now (call once a second); in replay it stays where the officer put it. */
  follow(nowMs) {
    if (!this.following) return;
    this.window.endMs = nowMs;
    this.render();
  }

  zoom(factor, aroundMs = this.cursorMs ?? this.window.endMs) {
    this.window.zoom(factor, aroundMs, Date.now());
    this.following = this.window.endMs >= Date.now() - 1000 && this.cursorMs === null;
    this.render();
    this.onWindow();
  }

  scroll(share) {
    this.window.scroll(share * this.window.spanMs, Date.now());
    this.following = this.window.endMs >= Date.now() - 1000 && this.cursorMs === null;
    this.render();
    this.onWindow();
  }

  /** The recorded spans [{startMs, endMs}] and marks [{kind: object|alert|command, t, id, text}] to draw. */
  setData(spans, marks) {
    this.data = { spans, marks };
    this.render();
  }

  /** The moment shown (replay), or null (live): only the cursor moves, unless the window must follow it. */
  setCursor(t) {
    this.cursorMs = t;
    if (t !== null && this.window.reveal(t)) {
      this.following = false;
      this.render();
      this.onWindow();
      return;
    }
    this.renderCursor();
  }

  /** Spans, marks, the range label and the cursor, for the window as it is now. */
  render() {
    const w = this.width;
    const win = this.window;
    setText(this.range, `${clock(win.startMs)}\u2013${clock(win.endMs)}`);
    const { spans, marks } = this.data || { spans: [], marks: [] };
    const place = (node, a, b) => {
      const x0 = Math.max(0, win.x(a, w));
      const x1 = Math.min(w, win.x(b, w));
      node.style.left = `${x0}px`;
      node.style.width = `${Math.max(1, x1 - x0)}px`;
    };
    this.spans.replaceChildren(...spans.filter((s) => s.endMs > win.startMs && s.startMs < win.endMs).map((s) => {
      const node = el("div", { class: "tl-span", dataset: { start: new Date(s.startMs).toISOString(),
        end: new Date(s.endMs).toISOString() } });
      place(node, s.startMs, s.endMs);
      return node;
    }));
    this.marks.replaceChildren(...marks.filter((m) => win.contains(m.t)).map((m) => {
      const node = el("div", { class: `tl-mark tl-${m.kind}`, title: `${clock(m.t)} ${m.text}`,
        dataset: { kind: m.kind, id: m.id, time: new Date(m.t).toISOString() } });
      node.style.left = `${win.x(m.t, w)}px`;
      return node;
    }));
    this.renderCursor();
  }

  renderCursor() {
    const win = this.window;
    const shown = this.cursorMs !== null && win.contains(this.cursorMs);
    this.cursor.hidden = !shown;
    if (shown) {
      this.cursor.style.left = `${win.x(this.cursorMs, this.width)}px`;
      this.cursor.dataset.time = new Date(this.cursorMs).toISOString();
    }
  }

  bindPointer() {
    let dragging = false;
    const at = (ev) => {
      const r = this.bar.getBoundingClientRect();
      return this.window.time(Math.min(r.width, Math.max(0, ev.clientX - r.left)), r.width || 1);
    };
    const showPreview = (t) => {
      this.preview.hidden = false;
      this.preview.style.left = `${this.window.x(t, this.width)}px`;
      this.preview.title = clock(t);
    };
    this.bar.addEventListener("pointerdown", (ev) => {
      if (ev.button !== 0) return;
      dragging = true;
      this.bar.setPointerCapture(ev.pointerId);
      showPreview(at(ev));
    });
    this.bar.addEventListener("pointermove", (ev) => {
      if (dragging) showPreview(at(ev));
    });
    this.bar.addEventListener("pointerup", (ev) => {
      if (!dragging) return;
      dragging = false;
      this.preview.hidden = true;
      const t = Math.min(at(ev), Date.now());
      this.following = false;
      this.onSeek(t);
    });
    this.bar.addEventListener("pointercancel", () => {
      dragging = false;
      this.preview.hidden = true;
    });
    this.bar.addEventListener("wheel", (ev) => {
      ev.preventDefault();
      this.zoom(ev.deltaY > 0 ? ZOOM_STEP : 1 / ZOOM_STEP, at(ev));
    }, { passive: false });
  }
}
