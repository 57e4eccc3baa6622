// Measuring on the map: distance and bearing (true, and magnetic from the World Magnetic Model at today's date)
// between two clicked points or from an asset to an object, and range rings around assets.

import L from "./leaflet.js";
import { el, setText } from "../core/dom.js";
import { metres } from "../core/format.js";
import { circle, declination, destination, inverse, magneticBearing } from "../core/geodesy.js";
import { positionNode, setPosition } from "../ui/positions.js";

const GEODESIC_STEP_M = 2000;

/** A geodesic from a to b as [lat, lon] vertices (straight on the map only when short). */
function geodesicLine(a, b, r) {
  const n = Math.max(1, Math.ceil(r.distanceM / GEODESIC_STEP_M));
  const pts = [];
  for (let i = 0; i <= n; i++) {
    const p = destination(a.lat, a.lon, r.azimuthDeg, (r.distanceM * i) / n);
    pts.push([p.lat, p.lon]);
  }
  return pts;
}

function signed(deg) {
  return `${deg >= 0 ? "+" : "\u2212"}${Math.abs(deg).toFixed(1)}\u00b0 ${deg >= 0 ? "E" : "W"}`;
}

function bearing(deg) {
  return `${deg.toFixed(1).padStart(5, "0")}\u00b0`;
}

/** Distance and bearings from a to b at `date`: what the panel shows. */
export function measurement(a, b, date = new Date()) {
  const r = inverse(a, b);
  const mag = declination(a.lat, a.lon, a.alt || 0, date);
  return {
    ...r,
    magneticDeg: magneticBearing(r.azimuthDeg, mag.deg),
    declination: mag,
    date,
  };
}

/** The measuring tool: click two points (or measure from an asset to an object); Escape ends it. */
export class MeasureTool {
  constructor(view, onMessage) {
    this.view = view;
    this.map = view.map;
    this.onMessage = onMessage;
    this.layer = L.layerGroup().addTo(this.map);
    this.active = false;
    this.from = null;
    this.panel = this.buildPanel();
  }

  buildPanel() {
    const from = positionNode(0, 0);
    const to = positionNode(0, 0);
    const distance = el("strong", { class: "measure-distance" });
    const bearings = el("span", { class: "measure-bearing" });
    const model = el("span", { class: "measure-model" });
    const title = el("span", { class: "measure-title" });
    const close = el("button", { text: "\u00d7", title: "Clear (Escape)", attrs: { type: "button" } });
    close.addEventListener("click", () => this.stop());
    const node = el("div", { class: "measure-panel leaflet-control", attrs: { id: "measure-panel", hidden: true } },
      el("div", { class: "measure-head" }, title, close),
      el("div", {}, "From ", from), el("div", {}, "To ", to), el("div", {}, distance, " ", bearings), model);
    L.DomEvent.disableClickPropagation(node);
    const Control = L.Control.extend({ options: { position: "bottomright" }, onAdd: () => node });
    new Control().addTo(this.map);
    return { node, from, to, distance, bearings, model, title };
  }

  /** Start measuring: the next clicks choose the two points. */
  start() {
    this.stop();
    this.active = true;
    this.map.getContainer().classList.add("measuring");
    this.onMessage("Click the first point, then the second; Escape ends measuring");
  }

  stop() {
    this.active = false;
    this.from = null;
    this.layer.clearLayers();
    this.panel.node.hidden = true;
    this.map.getContainer().classList.remove("measuring");
  }

  /** A map click ({lat, lon}) while measuring: returns whether it was used. */
  click(p) {
    if (!this.active) return false;
    if (!this.from) {
      this.layer.clearLayers();
      this.from = p;
      L.circleMarker([p.lat, p.lon], { radius: 4, className: "measure-point" }).addTo(this.layer);
      return true;
    }
    this.show(this.from, p, "Measured");
    this.from = null;
    return true;
  }

  /** Draw and describe the line from a to b ({lat, lon[, alt]}). */
  show(a, b, title) {
    const m = measurement(a, b);
    this.layer.clearLayers();
    L.polyline(geodesicLine(a, b, m), { className: "measure-line", interactive: false }).addTo(this.layer);
    for (const p of [a, b]) L.circleMarker([p.lat, p.lon], { radius: 4, className: "measure-point" }).addTo(this.layer);
    const text = `${metres(m.distanceM)} \u00b7 ${bearing(m.azimuthDeg)} T \u00b7 ${bearing(m.magneticDeg)} M`;
    L.tooltip({ permanent: true, direction: "right", className: "measure-label" })
      .setLatLng([b.lat, b.lon]).setContent(text).addTo(this.layer);
    const p = this.panel;
    setText(p.title, title);
    setPosition(p.from, a.lat, a.lon);
    setPosition(p.to, b.lat, b.lon);
    setText(p.distance, metres(m.distanceM));
    setText(p.bearings, `bearing ${bearing(m.azimuthDeg)} true, ${bearing(m.magneticDeg)} magnetic`);
    const d = m.declination;
    const day = m.date.toISOString().slice(0, 10);
    setText(p.model, `declination ${signed(d.deg)} (${d.model}, ${day}${d.valid ? "" : ", outside the model's years"})`);
    p.node.hidden = false;
    return m;
  }
}

/** Range rings around assets that the officer turned them on for, following the assets as they move. */
export class RangeRings {
  constructor(view, state, settings) {
    this.view = view;
    this.state = state;
    this.settings = settings;
    this.group = L.layerGroup();
    this.byAsset = new Map();
    view.overlay(this.group, "Range rings");
    state.on("asset", (a) => this.byAsset.has(a.name) && this.draw(a));
  }

  has(name) {
    return this.byAsset.has(name);
  }

  toggle(name) {
    if (this.byAsset.has(name)) {
      this.group.removeLayer(this.byAsset.get(name));
      this.byAsset.delete(name);
      return false;
    }
    this.byAsset.set(name, L.layerGroup().addTo(this.group));
    const a = this.state.getAsset(name);
    if (a) this.draw(a);
    return true;
  }

  draw(a) {
    const t = a.telemetry;
    const rings = this.byAsset.get(a.name);
    if (!t || !rings) return;
    rings.clearLayers();
    const { lat, lon } = t.position;
    for (const r of this.settings.get("rangeRingsM")) {
      L.polygon(circle(lat, lon, r), { className: "range-ring", interactive: false, fill: false }).addTo(rings);
      const north = destination(lat, lon, 0, r);
      L.tooltip({ permanent: true, direction: "center", className: "range-label" })
        .setLatLng([north.lat, north.lon]).setContent(metres(r)).addTo(rings);
    }
  }
}
