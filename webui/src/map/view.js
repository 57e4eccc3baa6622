// The map: offline graticule base, optional tile server from the settings, overlays and focusing.

import L from "./leaflet.js";
import { Graticule } from "./graticule.js";

/** A text-only attribution control (the tile server's attribution is shown as text, never as HTML). */
const TextAttribution = L.Control.extend({
  options: { position: "bottomright" },
  onAdd() {
    this.node = L.DomUtil.create("div", "leaflet-control map-attribution");
    return this.node;
  },
  setText(text) {
    if (this.node) this.node.textContent = text || "";
  },
});

export class MapView {
  constructor(container, settings) {
    this.settings = settings;
    this.map = L.map(container, {
      zoomControl: true,
      attributionControl: false,
      preferCanvas: false,
      worldCopyJump: true,
      maxZoom: 22,
    });
    const center = settings.get("mapCenter");
    this.map.setView(center || [0, 0], center ? settings.get("mapZoom") : 2);
    this.hasView = Boolean(center);
    this.offline = new Graticule();
    this.offline.addTo(this.map);
    this.tiles = null;
    this.attribution = new TextAttribution();
    this.attribution.addTo(this.map);
    L.control.scale({ imperial: false, position: "bottomleft" }).addTo(this.map);
    this.control = L.control.layers({}, {}, { collapsed: true, position: "topright" }).addTo(this.map);
    this.control.addBaseLayer(this.offline, "Offline grid");
    this.setTiles(settings.get("tileUrl"));
    settings.on("change", (changes) => {
      if ("tileUrl" in changes || "tileAttribution" in changes || "tileMaxZoom" in changes) {
        this.setTiles(settings.get("tileUrl"));
      }
    });
    this.highlight = null;
  }

  /** Use the tile server at `url` ({z}/{x}/{y} template) above the offline grid; "" for none. */
  setTiles(url) {
    if (this.tiles) {
      this.control.removeLayer(this.tiles);
      this.map.removeLayer(this.tiles);
      this.tiles = null;
    }
    if (url) {
      this.tiles = L.tileLayer(url, { maxZoom: this.settings.get("tileMaxZoom"), crossOrigin: true });
      this.tiles.addTo(this.map);
      this.control.addOverlay(this.tiles, "Tile server");
    }
    this.attribution.setText(url ? this.settings.get("tileAttribution") : "Offline grid");
  }

  overlay(layer, name, visible = true) {
    if (visible) layer.addTo(this.map);
    this.control.addOverlay(layer, name);
    return layer;
  }

  /** `fn({lat, lon})` for each click on the map (not on a marker or shape that takes clicks). */
  onClick(fn) {
    this.map.on("click", (ev) => fn({ lat: ev.latlng.lat, lon: ev.latlng.lng }));
  }

  onDoubleClick(fn) {
    this.map.on("dblclick", () => fn());
  }

  /** Centre on a point (without animation, so it is there at once) and ring it for a few seconds. */
  focus(lat, lon, zoom) {
    const z = Math.max(this.map.getZoom(), zoom || 17);
    this.map.setView([lat, lon], z, { animate: false });
    this.hasView = true;
    if (this.highlight) this.map.removeLayer(this.highlight);
    this.highlight = L.circleMarker([lat, lon], { radius: 22, className: "focus-ring", interactive: false });
    this.highlight.addTo(this.map);
    const ring = this.highlight;
    setTimeout(() => {
      if (this.highlight === ring) {
        this.map.removeLayer(ring);
        this.highlight = null;
      }
    }, 4000);
  }

  /** The first position seen sets the view when nothing else did. */
  firstView(lat, lon) {
    if (this.hasView) return;
    this.hasView = true;
    this.map.setView([lat, lon], this.settings.get("mapZoom"), { animate: false });
  }
}
