// The cursor's position in the chosen format, under the map; a click copies it, the menu changes the format.

import L from "./leaflet.js";
import { el } from "../core/dom.js";
import { FORMATS, FORMAT_NAMES } from "../core/coords.js";
import { positionNode, setPosition } from "../ui/positions.js";

export class CursorReadout {
  constructor(view, settings) {
    this.position = positionNode(NaN, NaN);
    this.position.id = "cursor-position";
    this.select = el("select", { attrs: { id: "coordinate-format", "aria-label": "Coordinate format" } },
      ...FORMATS.map((f) => el("option", { text: FORMAT_NAMES[f], attrs: { value: f } })));
    this.select.value = settings.get("coordinateFormat");
    this.select.addEventListener("change", () => settings.set({ coordinateFormat: this.select.value }));
    settings.on("change", (c) => {
      if ("coordinateFormat" in c) this.select.value = settings.get("coordinateFormat");
    });
    const node = el("div", { class: "cursor-readout leaflet-control" }, this.position, this.select);
    L.DomEvent.disableClickPropagation(node);
    const Control = L.Control.extend({ options: { position: "bottomleft" }, onAdd: () => node });
    new Control().addTo(view.map);
    view.map.on("mousemove", (ev) => setPosition(this.position, ev.latlng.lat, ev.latlng.lng));
  }
}
