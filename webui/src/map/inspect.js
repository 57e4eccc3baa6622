// Popups of the things on the map: an object's or an asset's position (copyable), with measuring from the
// asset that sees the object and range rings around an asset.

import L from "./leaflet.js";
import { el } from "../core/dom.js";
import { heading, speed } from "../core/format.js";
import { normalize } from "../core/geodesy.js";
import { positionNode, setPosition } from "../ui/positions.js";

function button(text, onClick) {
  const b = el("button", { text, attrs: { type: "button" } });
  b.addEventListener("click", onClick);
  return b;
}

export class Inspector {
  constructor(view, state, measure, rings) {
    this.view = view;
    this.state = state;
    this.measure = measure;
    this.rings = rings;
    this.popup = L.popup({ className: "inspect-popup", autoPan: false, closeOnClick: true, offset: [0, -8] });
    this.shown = null; // {kind: "asset" | "object", id, position: positionNode}
    state.on("asset", (a) => this.follow("asset", a.name, a.telemetry && a.telemetry.position));
    state.on("object", (o) => this.follow("object", o.id, o.fix.position));
  }

  open(kind, id, p, ...content) {
    const position = positionNode(p.lat, p.lon);
    this.shown = { kind, id, position };
    const body = el("div", { class: "inspect" }, content[0], content[1], el("div", {}, position, content[2] || ""), ...content.slice(3));
    this.popup.setLatLng([p.lat, p.lon]).setContent(body).openOn(this.view.map);
  }

  /** Close the popup (the officer's next click on the map is for the map, as in point mode). */
  close() {
    this.shown = null;
    this.view.map.closePopup(this.popup);
  }

  /** Keep an open popup on the thing it describes as it moves. */
  follow(kind, id, p) {
    const s = this.shown;
    if (!s || s.kind !== kind || s.id !== id || !p || !this.view.map.hasLayer(this.popup)) return;
    this.popup.setLatLng([p.lat, p.lon]);
    setPosition(s.position, p.lat, p.lon);
  }

  /** An object (from the state): class, score, position, and the distance from the asset that sees it. */
  object(id) {
    const o = this.state.getObject(id);
    if (!o) return;
    const f = o.fix;
    const p = f.position;
    const asset = this.state.getAsset(f.asset);
    const from = asset && asset.telemetry ? asset.telemetry.position : null;
    const motion = [speed(f.speed_mps), heading(f.heading_deg)].filter(Boolean).join(" ");
    this.open("object", id, p,
      el("strong", { text: `${f.label} ${Math.round(f.score * 100)}%` }),
      el("div", { text: `${f.asset}/${f.camera} \u00b7 ${f.object_id}${motion ? ` \u00b7 ${motion}` : ""}` }),
      ` \u00b1${Math.round(f.uncertainty ? f.uncertainty.ce90_m : 0)} m (CE90)`,
      from ? button(`Measure from ${f.asset}`, () => this.measure.show(
        { lat: from.lat, lon: from.lon }, { lat: p.lat, lon: p.lon }, `${f.asset} to ${f.label} ${f.object_id}`)) : null);
  }

  /** An asset: position, altitude and heading, range rings and measuring from it. */
  asset(name) {
    const a = this.state.getAsset(name);
    const t = a && a.telemetry;
    if (!t) return;
    const p = t.position;
    const rings = button(this.rings.has(name) ? "Hide range rings" : "Range rings", () => {
      rings.textContent = this.rings.toggle(name) ? "Hide range rings" : "Range rings";
    });
    const yaw = t.platform ? heading(normalize(t.platform.yaw_deg)) : "";
    this.open("asset", name, p,
      el("strong", { text: name }),
      el("div", { text: `${p.alt_m.toFixed(0)} m (${p.alt_ref || "ellipsoid"})${yaw ? ` \u00b7 heading ${yaw}` : ""}` }),
      "",
      rings);
  }
}
