// The asset list: online/offline (from the retained status and its last will), telemetry age, cameras.

import { el, setText } from "../core/dom.js";
import { age } from "../core/format.js";
import { positionNode, setPosition } from "./positions.js";

/** Telemetry older than this (ms) marks an online asset as stale. */
export const STALE_MS = 10000;

export function assetHealth(a, now = Date.now()) {
  if (a.status && a.status.state === "offline") return "offline";
  if (!a.status) return "unknown";
  if (!(now - a.lastTelemetryMs < STALE_MS)) return "stale";
  return "online";
}

export class AssetList {
  constructor(root, state, { onFocus, onWatch }) {
    this.state = state;
    this.onFocus = onFocus;
    this.onWatch = onWatch;
    this.rows = new Map();
    this.list = el("ul", { class: "asset-list", attrs: { id: "asset-list" } });
    root.append(el("div", { class: "panel-head" }, el("h2", { text: "Assets" })), this.list);
    state.on("asset", (a) => this.update(a));
    setInterval(() => this.tick(), 1000);
  }

  row(a) {
    const name = el("span", { class: "asset-name", text: a.name });
    const kind = el("span", { class: "asset-kind" });
    const health = el("span", { class: "asset-state" });
    const tel = el("span", { class: "asset-age" });
    const cams = el("div", { class: "asset-cams" });
    const pos = positionNode(NaN, NaN);
    const li = el("li", { class: "asset", attrs: { "data-asset": a.name } },
      el("div", { class: "asset-line" }, name, kind, health), el("div", { class: "asset-line" }, tel, cams),
      el("div", { class: "asset-line" }, pos));
    li.addEventListener("click", (ev) => {
      if (ev.target.closest("button")) return;
      this.onFocus(a.name);
    });
    const r = { li, kind, health, tel, cams, pos, camKey: "" };
    this.rows.set(a.name, r);
    const names = [...this.rows.keys()].sort();
    const next = names[names.indexOf(a.name) + 1];
    this.list.insertBefore(li, next ? this.rows.get(next).li : null);
    return r;
  }

  update(a) {
    const r = this.rows.get(a.name) || this.row(a);
    setText(r.kind, a.status ? a.status.kind.replace("_", " ") : "");
    if (a.telemetry) setPosition(r.pos, a.telemetry.position.lat, a.telemetry.position.lon);
    const cams = (a.status && a.status.cameras) || [];
    const key = cams.map((c) => `${c.camera}:${c.stream}`).join(",");
    if (key !== r.camKey) {
      r.camKey = key;
      r.cams.replaceChildren(
        ...cams.map((c) =>
          el("button", {
            class: `cam-btn stream-${c.stream}`,
            text: c.camera,
            title: `${c.modality} ${c.width}\u00d7${c.height}, stream ${c.stream}${c.detail ? `: ${c.detail}` : ""}`,
            attrs: { type: "button", "data-camera": c.camera },
            on: { click: () => this.onWatch(a.name, c.camera) },
          }),
        ),
      );
    }
    this.paint(a, r);
  }

  paint(a, r) {
    const h = assetHealth(a);
    setText(r.health, h);
    for (const s of ["online", "offline", "stale", "unknown"]) r.li.classList.toggle(`asset-${s}`, s === h);
    setText(r.tel, `telemetry ${age(a.lastTelemetryMs)}`);
    r.li.title = a.status && a.status.reason ? a.status.reason : "";
  }

  tick() {
    for (const [name, r] of this.rows) {
      const a = this.state.assets.get(name);
      if (a) this.paint(a, r);
    }
  }
}
