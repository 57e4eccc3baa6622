// The map's search box: a position in MGRS, UTM, decimal degrees or DMS centres the map on it; an asset's name
// focuses the asset.

import L from "./leaflet.js";
import { el } from "../core/dom.js";
import { parsePosition, FORMAT_NAMES } from "../core/coords.js";
import { positionNode } from "../ui/positions.js";

export class SearchBox {
  constructor(view, state, { onAsset, onMessage }) {
    this.view = view;
    this.state = state;
    this.onAsset = onAsset;
    this.onMessage = onMessage;
    this.marker = null;
    this.input = el("input", {
      class: "map-search",
      attrs: { id: "map-search", type: "search", placeholder: "MGRS, UTM, lat lon or asset", "aria-label": "Go to",
        autocomplete: "off", spellcheck: "false" },
    });
    const form = el("form", { class: "map-search-form leaflet-control", attrs: { role: "search" } }, this.input);
    form.addEventListener("submit", (ev) => {
      ev.preventDefault();
      this.go(this.input.value);
    });
    L.DomEvent.disableClickPropagation(form);
    L.DomEvent.disableScrollPropagation(form);
    const Control = L.Control.extend({ options: { position: "topleft" }, onAdd: () => form });
    new Control().addTo(view.map);
  }

  focus() {
    this.input.focus();
    this.input.select();
  }

  /** Go to what was typed; returns whether it was understood. */
  go(text) {
    const query = String(text || "").trim();
    if (!query) return false;
    const p = parsePosition(query);
    if (p) {
      this.view.focus(p.lat, p.lon, 17);
      if (this.marker) this.view.map.removeLayer(this.marker);
      const content = el("div", { class: "search-result" }, el("strong", { text: FORMAT_NAMES[p.format] }), " ",
        el("span", { text: query }), el("br"), positionNode(p.lat, p.lon));
      this.marker = L.circleMarker([p.lat, p.lon], { radius: 6, className: "search-marker" })
        .bindPopup(content, { autoPan: false }).addTo(this.view.map).openPopup();
      return true;
    }
    const found = this.state.allAssets().find((a) => a.name.toLowerCase() === query.toLowerCase());
    const name = found ? found.name : null;
    if (name) {
      this.onAsset(name);
      return true;
    }
    this.onMessage(`"${query}" is not a position (MGRS, UTM, decimal or DMS) nor an asset`);
    return false;
  }
}
