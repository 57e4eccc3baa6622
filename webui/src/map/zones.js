// Zones: GeoJSON polygons drawn, edited and deleted on the map through the REST API.

import L from "./leaflet.js";
import { el } from "../core/dom.js";

function ring(zone) {
  const g = zone.geometry || zone.polygon || {};
  const coords = (g.coordinates && g.coordinates[0]) || [];
  return coords.slice(0, -1).map(([lon, lat]) => [lat, lon]);
}

function geometry(latlngs) {
  const pts = latlngs.map((p) => [p.lng, p.lat]);
  return { type: "Polygon", coordinates: [[...pts, pts[0]]] };
}

export class ZoneLayer {
  constructor(view, api, state, onMessage) {
    this.view = view;
    this.map = view.map;
    this.api = api;
    this.state = state;
    this.onMessage = onMessage;
    this.group = L.layerGroup();
    this.byId = new Map();
    this.drawing = null;
    this.editing = null;
    this.enabled = false;
    this.shown = false;
    state.on("zone", (z) => this.draw(z));
    state.on("zone-removed", (id) => this.erase(id));
  }

  async enable() {
    this.enabled = this.api.has("/zones");
    if (!this.enabled) return false;
    if (!this.shown) this.view.overlay(this.group, "Zones");
    this.shown = true;
    try {
      const page = await this.api.get("/zones");
      for (const z of page.items || []) this.state.applyZone(z);
    } catch (err) {
      console.warn("zones unavailable", err.message);
    }
    return true;
  }

  draw(z) {
    this.erase(z.id);
    const pts = ring(z);
    if (pts.length < 3) return;
    const poly = L.polygon(pts, { className: `zone severity-${z.severity || "warning"}` });
    const label = document.createElement("span");
    label.textContent = z.name || z.id;
    poly.bindTooltip(label, { sticky: true });
    poly.on("click", () => this.select(z.id));
    poly.addTo(this.group);
    this.byId.set(z.id, poly);
  }

  erase(id) {
    const poly = this.byId.get(id);
    if (poly) {
      this.group.removeLayer(poly);
      this.byId.delete(id);
    }
  }

  /** Start drawing: clicks add corners, Enter or double-click saves, Escape cancels. */
  start() {
    if (!this.enabled || !this.api.mayCommand) return;
    this.cancel();
    const line = L.polyline([], { className: "zone-draft", interactive: false }).addTo(this.map);
    this.drawing = { line, points: [] };
    this.map.doubleClickZoom.disable();
    this.onMessage("Click the zone's corners; Enter or double-click to save, Escape to cancel");
  }

  /** Whether a zone is being drawn (Enter finishes it). */
  get isDrawing() {
    return this.drawing !== null;
  }

  /** A map click at `{lat, lon}` while drawing adds a corner: returns whether it was used. */
  click({ lat, lon }) {
    if (!this.drawing) return false;
    this.drawing.points.push(L.latLng(lat, lon));
    this.drawing.line.setLatLngs(this.drawing.points);
    return true;
  }

  async finish() {
    const d = this.drawing;
    if (!d) return;
    this.cancel();
    if (d.points.length < 3) {
      this.onMessage("A zone needs at least three corners");
      return;
    }
    const name = `zone ${new Date().toISOString().slice(11, 19)}`;
    try {
      const z = await this.api.post("/zones", { name, geometry: geometry(d.points) });
      this.state.applyZone(z);
      this.onMessage(`Zone ${name} saved`);
    } catch (err) {
      this.onMessage(`Zone refused: ${err.message}`);
    }
  }

  cancel() {
    if (this.drawing) {
      this.map.removeLayer(this.drawing.line);
      this.drawing = null;
      setTimeout(() => this.map.doubleClickZoom.enable(), 0);
    }
    this.stopEdit();
  }

  /** Edit a zone: drag its corners, then save or delete from the popup. */
  select(id) {
    if (!this.api.mayCommand || this.drawing) return;
    this.stopEdit();
    const z = this.state.zones.get(id);
    const poly = this.byId.get(id);
    if (!z || !poly) return;
    const pts = poly.getLatLngs()[0];
    const handles = pts.map((p, i) => {
      const m = L.marker(p, { draggable: true, icon: L.divIcon({ className: "zone-handle", iconSize: [12, 12] }) });
      m.on("drag", () => {
        pts[i] = m.getLatLng();
        poly.setLatLngs(pts);
      });
      return m.addTo(this.map);
    });
    const save = el("button", { text: "Save", attrs: { type: "button" } });
    const del = el("button", { text: "Delete", attrs: { type: "button" } });
    const title = el("strong", { text: z.name || z.id });
    const popup = L.popup({ closeOnClick: false }).setLatLng(pts[0]).setContent(el("div", { class: "zone-popup" }, title, save, del));
    popup.openOn(this.map);
    const path = `/zones/${encodeURIComponent(id)}`;
    save.addEventListener("click", async () => {
      try {
        this.state.applyZone(await this.api.patch(path, { geometry: geometry(pts) }));
        this.onMessage("Zone saved");
      } catch (err) {
        this.onMessage(`Zone refused: ${err.message}`);
      }
      this.stopEdit();
    });
    del.addEventListener("click", async () => {
      try {
        await this.api.delete(path);
        this.state.removeZone(id);
      } catch (err) {
        this.onMessage(`Zone not deleted: ${err.message}`);
      }
      this.stopEdit();
    });
    this.editing = { handles, popup };
  }

  stopEdit() {
    if (!this.editing) return;
    for (const h of this.editing.handles) this.map.removeLayer(h);
    this.map.closePopup(this.editing.popup);
    this.editing = null;
  }
}
