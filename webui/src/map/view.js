// The map: its layer control (base layers come from layers.js), attribution, scale, overlays and focusing.

import L from "./leaflet.js";
import "./map.css";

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

/** How long a position of an asset without video waits for one with video before it sets the first view. */
const FIRST_VIEW_WAIT_MS = 5000;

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
    // the panes around the map change size (the replay bar appears under the video): Leaflet must know, or its
    // centre is no longer the middle of what the officer sees
    new ResizeObserver(() => this.map.invalidateSize()).observe(container);
    this.attribution = new TextAttribution();
    this.attribution.addTo(this.map);
    L.control.scale({ imperial: false, position: "bottomleft" }).addTo(this.map);
    this.control = L.control.layers({}, {}, { collapsed: true, position: "topright" }).addTo(this.map);
    this.highlight = null;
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

  /**
   * The first position seen sets the view when nothing else did: an asset with live video at once (what the
   * officer's first camera shows), any other (a USV) only if no such asset reports within `FIRST_VIEW_WAIT_MS`.
   */
  firstView(lat, lon, withVideo) {
    if (this.hasView) return;
    if (withVideo) {
      clearTimeout(this.fallbackView);
      this.hasView = true;
      this.map.setView([lat, lon], this.settings.get("mapZoom"), { animate: false });
      return;
    }
    if (this.fallbackView === undefined) {
      this.fallbackView = setTimeout(() => this.firstView(lat, lon, true), FIRST_VIEW_WAIT_MS);
    }
  }
}
