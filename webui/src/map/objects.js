// Tracked objects on the map: one marker per object id by class (clustered, dimmed once ended), the error
// ellipse of the newest fix, and its recent trail labelled with speed and heading once it has moved.

import L from "./leaflet.js";
import { clusterGroup } from "./cluster.js";
import { ellipse } from "../core/geo.js";
import { heading, latlon, speed } from "../core/format.js";

const GLYPH = { person: "P", vehicle: "V", vessel: "S", unknown: "?" };
export const MAX_ELLIPSES = 150;
export const MAX_LINES = 150;

/** The marker's glyph: it carries the object's id and the capture time of the fix it stands at. */
function glyphNode(id, label) {
  const node = document.createElement("div");
  node.className = "ev-glyph";
  node.dataset.id = id;
  node.textContent = GLYPH[label] || "?";
  return node;
}

function markerIcon(node, label) {
  return L.divIcon({ html: node, className: `ev-marker ev-${label}`, iconSize: [22, 22], iconAnchor: [11, 11] });
}

function tooltipNode(o) {
  const f = o.fix;
  const node = document.createElement("div");
  const title = document.createElement("strong");
  title.textContent = `${f.label} ${Math.round(f.score * 100)}%`;
  const info = document.createElement("div");
  info.textContent = `${f.asset}/${f.camera} \u00b7 ${f.source} ${f.object_id}`;
  const where = document.createElement("div");
  where.textContent = latlon(f.position.lat, f.position.lon);
  node.append(title, info, where);
  return node;
}

export class ObjectLayer {
  constructor(view, state, onSelect) {
    this.view = view;
    this.onSelect = onSelect;
    this.cluster = clusterGroup();
    this.ellipses = L.layerGroup();
    this.lines = L.layerGroup();
    this.byId = new Map();
    view.overlay(this.lines, "Tracks");
    view.overlay(this.ellipses, "Error ellipses");
    view.overlay(this.cluster, "Events");
    state.on("object", (o) => this.update(o));
    state.on("object-removed", (o) => this.remove(o.id));
  }

  /** Make object `id`'s own marker visible (zoom in or spread its cluster when it is inside one), centred on `at`. */
  reveal(id, at) {
    const e = this.byId.get(id);
    if (!e || !this.view.map.hasLayer(this.cluster)) return;
    this.cluster.zoomToShowLayer(e.marker, () => this.view.map.panTo(at, { animate: false }));
  }

  update(o) {
    const f = o.fix;
    const at = [f.position.lat, f.position.lon];
    let e = this.byId.get(o.id);
    if (!e) {
      const glyph = glyphNode(o.id, f.label);
      const marker = L.marker(at, { icon: markerIcon(glyph, f.label), keyboard: false });
      marker.on("click", () => this.onSelect(o.id));
      e = { marker, glyph, label: f.label, ellipse: null, line: null, tip: null };
      this.byId.set(o.id, e);
      marker.bindTooltip(() => tooltipNode(o), { direction: "top", offset: [0, -10] });
      this.cluster.addLayer(marker);
    } else {
      if (f.label !== e.label) {
        e.label = f.label;
        e.glyph = glyphNode(o.id, f.label);
        e.marker.setIcon(markerIcon(e.glyph, f.label));
      }
      e.marker.setLatLng(at);
      this.byId.delete(o.id);
      this.byId.set(o.id, e);
    }
    this.drawEllipse(e, f);
    if (o.points.length >= 2) this.drawLine(e, o);
    this.trim();
    e.glyph.dataset.captureTime = f.capture_time;
    e.glyph.classList.toggle("ended", Boolean(o.ended));
  }

  drawEllipse(e, f) {
    const u = f.uncertainty;
    if (!u || !(u.ellipse_major_m > 0)) return;
    const pts = ellipse(f.position.lat, f.position.lon, u.ellipse_major_m, Math.max(u.ellipse_minor_m, 0.1),
      u.ellipse_azimuth_deg);
    if (e.ellipse) e.ellipse.setLatLngs(pts);
    else {
      e.ellipse = L.polygon(pts, { className: `ellipse ellipse-${f.label}`, interactive: false });
      e.ellipse.addTo(this.ellipses);
    }
  }

  drawLine(e, o) {
    const pts = o.points.map((p) => [p[0], p[1]]);
    if (e.line) e.line.setLatLngs(pts);
    else {
      e.line = L.polyline(pts, { className: `track-line track-${o.fix.label}`, interactive: false });
      e.line.addTo(this.lines);
      e.tip = document.createElement("span");
      e.marker.bindTooltip(e.tip, { permanent: true, direction: "right", offset: [10, 0], className: "track-label" });
    }
    const f = o.fix;
    e.tip.textContent = [speed(f.speed_mps), heading(f.heading_deg)].filter(Boolean).join(" ") || o.id;
  }

  /** Keep ellipses and lines only for the most recently updated objects. */
  trim() {
    let n = 0;
    const entries = [...this.byId.values()];
    for (let i = entries.length - 1; i >= 0; i--, n++) {
      const e = entries[i];
      if (n >= MAX_ELLIPSES && e.ellipse) {
        this.ellipses.removeLayer(e.ellipse);
        e.ellipse = null;
      }
      if (n >= MAX_LINES && e.line) {
        this.lines.removeLayer(e.line);
        e.line = null;
      }
    }
  }

  remove(id) {
    const e = this.byId.get(id);
    if (!e) return;
    this.cluster.removeLayer(e.marker);
    if (e.ellipse) this.ellipses.removeLayer(e.ellipse);
    if (e.line) this.lines.removeLayer(e.line);
    this.byId.delete(id);
  }

  get markerCount() {
    return this.byId.size;
  }
}
