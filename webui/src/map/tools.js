// A column of map tool buttons under the zoom control (measure, overlays).

import L from "./leaflet.js";
import { el } from "../core/dom.js";

/** Add buttons [{id, text, title, onClick}] to the map; returns them by id. */
export function mapTools(view, buttons) {
  const byId = {};
  const node = el("div", { class: "map-tools leaflet-bar leaflet-control" });
  for (const b of buttons) {
    const button = el("button", { text: b.text, title: b.title, attrs: { type: "button", id: b.id } });
    button.addEventListener("click", b.onClick);
    node.append(button);
    byId[b.id] = button;
  }
  L.DomEvent.disableClickPropagation(node);
  const Control = L.Control.extend({ options: { position: "topleft" }, onAdd: () => node });
  new Control().addTo(view.map);
  return byId;
}
