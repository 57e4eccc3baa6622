// USV obstacles: an oriented rectangle of each obstacle's length and width; old reports fade out.

import L from "./leaflet.js";
import { orientedRectangle } from "../core/geo.js";

export const OBSTACLE_TTL_MS = 30000;

function tip(o) {
  const node = document.createElement("div");
  node.textContent =
    `${o.obstacle_id}: ${o.size.length_m.toFixed(1)} \u00d7 ${o.size.width_m.toFixed(1)} \u00d7 ` +
    `${o.size.height_m.toFixed(1)} m \u00b7 ${Math.round(o.confidence * 100)}% \u00b7 ${o.seen_by.join(", ")}`;
  return node;
}

export class ObstacleLayer {
  constructor(view, state) {
    this.group = L.layerGroup();
    this.byKey = new Map();
    view.overlay(this.group, "USV obstacles");
    state.on("obstacle", (o, key) => this.update(o, key));
    state.on("obstacle-removed", (o, key) => this.remove(key));
  }

  update(o, key) {
    const corners = orientedRectangle(o.position.lat, o.position.lon, Math.max(o.size.length_m, 0.5),
      Math.max(o.size.width_m, 0.5), o.heading_deg || 0);
    let e = this.byKey.get(key);
    if (!e) {
      const poly = L.polygon(corners, { className: "obstacle" });
      poly.bindTooltip(() => tip(e.item), { sticky: true });
      poly.addTo(this.group);
      e = { poly, item: o };
      this.byKey.set(key, e);
    } else {
      e.poly.setLatLngs(corners);
    }
    e.item = o;
    e.seen = Date.now();
  }

  remove(key) {
    const e = this.byKey.get(key);
    if (!e) return;
    this.group.removeLayer(e.poly);
    this.byKey.delete(key);
  }

  /** Remove obstacles no report mentioned for a while (the water moves). */
  tick(now = Date.now()) {
    for (const [key, e] of this.byKey) if (now - e.seen > OBSTACLE_TTL_MS) this.remove(key);
  }
}
