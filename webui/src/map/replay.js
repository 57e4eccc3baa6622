// Replay on the map: the objects of the replayed clip (its objects GeoJSON) at their positions at the moment shown.

import L from "./leaflet.js";
import { positionAt } from "../core/replaytime.js";

const GLYPH = { person: "P", vehicle: "V", vessel: "S", unknown: "?" };

/** The replayed marker's glyph: the object's id and the time it stands at (`data-time`). */
function glyphNode(id, label) {
  const node = document.createElement("div");
  node.className = "ev-glyph";
  node.dataset.id = id;
  node.textContent = GLYPH[label] || "?";
  return node;
}

export class ReplayLayer {
  /** `view`: the MapView; the layer ("Replay") is on the map only while replaying. */
  constructor(view) {
    this.view = view;
    this.group = L.layerGroup();
    this.view.control.addOverlay(this.group, "Replay");
    this.paths = [];
    this.markers = new Map();
  }

  /** The paths ([{id, label, points: [{lat, lon, t}]}], core/replaytime.js objectPaths) of the clip replayed. */
  setPaths(paths) {
    this.paths = paths;
    if (!this.view.map.hasLayer(this.group)) this.group.addTo(this.view.map);
  }

  /** Move every replayed object to where it was at `t` (epoch ms); those not seen then are hidden. */
  at(t) {
    const seen = new Set();
    for (const p of this.paths) {
      const pos = positionAt(p.points, t);
      if (!pos) continue;
      seen.add(p.id);
      let m = this.markers.get(p.id);
      if (!m) {
        const glyph = glyphNode(p.id, p.label);
        const icon = L.divIcon({ html: glyph, className: `ev-marker replay-marker ev-${p.label}`, iconSize: [22, 22],
          iconAnchor: [11, 11] });
        m = { marker: L.marker([pos.lat, pos.lon], { icon, keyboard: false, interactive: false }), glyph };
        this.markers.set(p.id, m);
        this.group.addLayer(m.marker);
      } else {
        m.marker.setLatLng([pos.lat, pos.lon]);
      }
      m.glyph.dataset.time = new Date(t).toISOString();
    }
    for (const [id, m] of this.markers) {
      if (seen.has(id)) continue;
      this.group.removeLayer(m.marker);
      this.markers.delete(id);
    }
  }

  /** Leave replay: no replayed markers. */
  clear() {
    this.paths = [];
    this.group.clearLayers();
    this.markers.clear();
    this.view.map.removeLayer(this.group);
  }
}
