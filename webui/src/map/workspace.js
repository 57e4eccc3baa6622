// The map's working tools in one place: base layers, the cursor position, the search box, measuring, range
// rings, popups of objects and assets, and overlays (reference layers, import, export).

import { BaseLayers } from "./layers.js";
import { CursorReadout } from "./cursor.js";
import { Inspector } from "./inspect.js";
import { MeasureTool, RangeRings } from "./measure.js";
import { Overlays } from "./overlays.js";
import { SearchBox } from "./search.js";
import { mapTools } from "./tools.js";
import { bindPositions } from "../ui/positions.js";

export class MapWorkspace {
  constructor(view, { api, state, settings, onMessage, onAsset }) {
    this.api = api;
    bindPositions(settings, onMessage);
    this.bases = new BaseLayers(view, api, settings);
    this.search = new SearchBox(view, state, { onAsset, onMessage });
    this.cursor = new CursorReadout(view, settings);
    this.measure = new MeasureTool(view, onMessage);
    this.rings = new RangeRings(view, state, settings);
    this.inspector = new Inspector(view, state, this.measure, this.rings);
    this.overlays = new Overlays(view, api, onMessage);
    this.tools = mapTools(view, [
      { id: "tool-measure", text: "Measure", title: "Distance and bearing between two points (m)", onClick: () => this.measure.start() },
      { id: "tool-overlays", text: "Overlays", title: "Import KML, KMZ or GeoJSON; export objects, tracks and zones", onClick: () => this.overlays.open(api.mayCommand) },
    ]);
  }

  /** After login: the back end's base layers and reference layers. */
  async load() {
    await this.bases.load();
    this.tools["tool-overlays"].hidden = !this.overlays.available;
    await this.overlays.load();
  }

  /** A map click ({lat, lon}): returns whether a tool used it. */
  click(location) {
    return this.measure.click(location);
  }

  escape() {
    this.measure.stop();
  }
}
