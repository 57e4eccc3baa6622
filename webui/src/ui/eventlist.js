// The event list: one row per object (track), updated in place, newest first: class, camera, first and last
// seen with the duration, position with its error, speed and heading, the back end's phase (new, update,
// end), snapshot. Filters by class, asset, time and whether ended objects show; click to focus; a Replay button
// (where the back end records) replays the object's camera from when it was first seen.

import { el, setText } from "../core/dom.js";
import { age, clock, heading, speed } from "../core/format.js";
import { positionNode, setPosition } from "./positions.js";

export const MAX_ROWS = 300;
const WINDOWS = [
  ["all", "Any time", Infinity],
  ["5m", "Last 5 min", 5 * 60e3],
  ["15m", "Last 15 min", 15 * 60e3],
  ["1h", "Last hour", 60 * 60e3],
];

/** A duration in ms as "42 s", "3 min 5 s" or "1 h 2 min". */
export function duration(dt) {
  const s = Math.max(0, Math.round(dt / 1000));
  if (s < 60) return `${s} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${s % 60} s`;
  return `${Math.floor(s / 3600)} h ${Math.floor((s % 3600) / 60)} min`;
}

export class EventList {
  /**
   * `onFocus(id, at)`: a row was clicked, `at` the [lat, lon] it shows (a newer fix may not be drawn yet);
   * `onReplay(id)`: its Replay button was (shown once `showReplay(true)`).
   */
  constructor(root, state, snapshots, onFocus, onReplay) {
    this.state = state;
    this.snapshots = snapshots;
    this.onFocus = onFocus;
    this.onReplay = onReplay;
    this.replayable = false;
    this.rows = new Map();
    this.selected = null;
    this.pending = false;
    this.classSel = el(
      "select",
      { class: "filter", attrs: { "aria-label": "Filter by class", id: "filter-class" } },
      ...["", "person", "vehicle", "vessel", "unknown"].map((v) => el("option", { attrs: { value: v }, text: v || "All classes" })),
    );
    this.assetSel = el("select", { class: "filter", attrs: { "aria-label": "Filter by asset", id: "filter-asset" } },
      el("option", { attrs: { value: "" }, text: "All assets" }));
    this.timeSel = el("select", { class: "filter", attrs: { "aria-label": "Filter by time", id: "filter-time" } },
      ...WINDOWS.map(([v, t]) => el("option", { attrs: { value: v }, text: t })));
    this.endedBox = el("input", { attrs: { type: "checkbox", id: "filter-ended", "aria-label": "Show ended objects" } });
    const ended = el("label", { class: "filter-ended", attrs: { for: "filter-ended", title: "Show ended objects" } },
      this.endedBox, el("span", { text: "Ended" }));
    for (const s of [this.classSel, this.assetSel, this.timeSel, this.endedBox]) {
      s.addEventListener("change", () => this.refresh());
    }
    this.count = el("span", { class: "count", text: "0" });
    this.list = el("ol", { class: "event-list", attrs: { id: "event-list", "aria-live": "off" } });
    root.append(
      el("div", { class: "panel-head" }, el("h2", { text: "Events" }), this.count),
      el("div", { class: "filters" }, this.classSel, this.assetSel, this.timeSel, ended),
      this.list,
    );
    state.on("object", (o) => this.schedule(o));
    state.on("object-removed", (o) => this.drop(o.id));
    state.on("asset", (a) => this.addAsset(a.name));
    setInterval(() => this.refreshAges(), 5000);
  }

  addAsset(name) {
    if ([...this.assetSel.options].some((o) => o.value === name)) return;
    this.assetSel.append(el("option", { attrs: { value: name }, text: name }));
  }

  passes(o) {
    const f = o.fix;
    if (this.classSel.value && f.label !== this.classSel.value) return false;
    if (this.assetSel.value && f.asset !== this.assetSel.value) return false;
    if (o.ended && !this.endedBox.checked) return false;
    const w = WINDOWS.find(([v]) => v === this.timeSel.value);
    if (w && Number.isFinite(w[2]) && Date.now() - o.lastMs > w[2]) return false;
    return true;
  }

  /** Updates are batched to one DOM pass per animation frame (detections arrive at 5 frames/s). */
  schedule(o) {
    this.dirty = this.dirty || new Map();
    this.dirty.set(o.id, o);
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      const batch = [...this.dirty.values()];
      this.dirty.clear();
      for (const obj of batch) this.upsert(obj);
      this.trim();
      setText(this.count, String(this.rows.size));
    });
  }

  row(o) {
    const thumb = el("img", { class: "thumb", attrs: { alt: "", hidden: true } });
    const glyph = el("span", { class: `ev-dot ev-${o.fix.label}` });
    const title = el("span", { class: "ev-title" });
    const phase = el("span", { class: "ev-phase" });
    const meta = el("span", { class: "ev-meta" });
    const seen = el("span", { class: "ev-seen" });
    const pos = positionNode(o.fix.position.lat, o.fix.position.lon);
    const when = el("time", { class: "ev-time" });
    const replay = el("button", { class: "ev-replay", text: "Replay", attrs: { type: "button", hidden: !this.replayable,
      title: "Replay its camera from when it was first seen" } });
    replay.addEventListener("click", (ev) => {
      ev.stopPropagation();
      this.select(o.id, false);
      this.onReplay(o.id);
    });
    const li = el("li", { class: "event", attrs: { tabindex: "-1", "data-id": o.id } }, thumb, glyph,
      el("div", { class: "ev-body" }, el("div", {}, title, phase), meta, seen, pos), el("div", { class: "ev-side" }, when, replay));
    li.addEventListener("click", () => this.select(o.id, true));
    if (this.snapshots.available && o.fix.snapshot !== false) this.snapshots.show(o.id, thumb);
    return { li, title, phase, meta, seen, pos, when };
  }

  upsert(o) {
    let r = this.rows.get(o.id);
    if (!this.passes(o)) {
      if (r) this.drop(o.id);
      return;
    }
    if (!r) {
      r = this.row(o);
      this.rows.set(o.id, r);
    }
    const f = o.fix;
    const ev = o.event;
    setText(r.title, `${ev ? ev.label : f.label} ${Math.round((ev ? ev.best_score : f.score) * 100)}%`);
    setText(r.phase, ev ? ev.phase : "");
    r.phase.dataset.phase = ev ? ev.phase : "";
    r.li.classList.toggle("ended", Boolean(o.ended));
    const motion = [speed(f.speed_mps), heading(f.heading_deg)].filter(Boolean).join(" ");
    setText(r.meta, [`${f.asset}/${f.camera}`, `\u00b1${f.uncertainty.ce90_m.toFixed(0)} m`, motion].filter(Boolean)
      .join(" \u00b7 "));
    const firstMs = ev ? Date.parse(ev.first_seen) : o.firstMs;
    if (Number.isFinite(firstMs)) r.li.dataset.firstSeen = new Date(firstMs).toISOString();
    setText(r.seen, `${clock(firstMs)}\u2013${clock(o.lastMs)} (${duration(o.lastMs - firstMs)})`);
    setPosition(r.pos, f.position.lat, f.position.lon);
    setText(r.when, clock(o.lastMs));
    if (Number.isFinite(o.lastMs)) r.when.dateTime = new Date(o.lastMs).toISOString();
    r.when.title = age(o.lastMs);
    if (this.list.firstChild !== r.li) this.list.prepend(r.li);
    this.rows.delete(o.id);
    this.rows.set(o.id, r);
  }

  trim() {
    while (this.rows.size > MAX_ROWS) this.drop(this.rows.keys().next().value);
  }

  drop(id) {
    const r = this.rows.get(id);
    if (!r) return;
    r.li.remove();
    this.rows.delete(id);
    if (this.selected === id) this.selected = null;
  }

  refresh() {
    for (const id of [...this.rows.keys()]) this.drop(id);
    const all = [...this.state.objects.values()].filter((o) => this.passes(o));
    for (const o of all.slice(-MAX_ROWS)) this.upsert(o);
    setText(this.count, String(this.rows.size));
  }

  refreshAges() {
    if (this.timeSel.value !== "all") {
      this.refresh();
      return;
    }
    for (const [id, r] of this.rows) {
      const o = this.state.objects.get(id);
      if (o) r.when.title = age(o.lastMs);
    }
  }

  select(id, focus) {
    if (this.selected && this.rows.has(this.selected)) this.rows.get(this.selected).li.classList.remove("selected");
    this.selected = id;
    const r = this.rows.get(id);
    if (r) {
      r.li.classList.add("selected");
      r.li.scrollIntoView({ block: "nearest" });
    }
    if (focus) this.onFocus(id, r ? shownAt(r) : null);
  }

  /** Move the selection by `delta` rows (keyboard j/k). */
  move(delta) {
    const items = [...this.list.children];
    if (!items.length) return;
    const i = items.findIndex((li) => li.dataset.id === this.selected);
    const next = items[Math.min(items.length - 1, Math.max(0, i < 0 ? 0 : i + delta))];
    this.select(next.dataset.id, false);
  }

  focusSelected() {
    if (this.selected) this.onFocus(this.selected, this.rows.has(this.selected) ? shownAt(this.rows.get(this.selected)) : null);
  }

  /** Show the rows' Replay buttons (the back end records and serves clips). */
  showReplay(on) {
    this.replayable = on;
    for (const b of this.list.querySelectorAll(".ev-replay")) b.hidden = !on;
  }

  focusFilter() {
    this.classSel.focus();
  }
}

/** The [lat, lon] a row shows. */
function shownAt(r) {
  return [Number(r.pos.dataset.lat), Number(r.pos.dataset.lon)];
}
