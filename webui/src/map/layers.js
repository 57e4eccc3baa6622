// Base layers and orthophotos: the back end's offline tile sets (MBTiles/PMTiles maps as base layers, GeoTIFF
// orthophotos drawn over whichever base is shown), the online tile server of the settings, and the graticule.
//
// Tiles come from /api/v1/basemaps with the session token in a header, never in the URL: raster tiles are
// fetched and shown as object URLs, vector tiles (Mapbox Vector Tiles) are drawn on canvas by protomaps-leaflet.

import L from "./leaflet.js";
import { Graticule } from "./graticule.js";

/** A tile set shows down to this many zooms below its lowest (scaled tiles); further out Leaflet would have to
 * walk every tile of the world at the native zoom. */
const BELOW_NATIVE_ZOOMS = 3;
const EMPTY_TILE = "data:image/gif;base64,R0lGODlhAQABAIAAAAAAAP///yH5BAEAAAAALAAAAAABAAEAAAIBRAA7";
export const GRID = "grid";
export const ONLINE = "online";

/** A raster tile layer fetching its tiles with the session's headers; 204 answers are empty tiles. */
export const AuthTileLayer = L.TileLayer.extend({
  initialize(url, headers, options) {
    L.TileLayer.prototype.initialize.call(this, url, options);
    this.headers = headers;
    this.on("tileunload", (ev) => ev.tile.abort && ev.tile.abort.abort());
  },

  createTile(coords, done) {
    const tile = document.createElement("img");
    tile.alt = "";
    tile.setAttribute("role", "presentation");
    const abort = new AbortController();
    tile.abort = abort;
    fetch(this.getTileUrl(coords), { headers: this.headers(), signal: abort.signal })
      .then(async (res) => {
        if (res.status === 204) return null;
        if (!res.ok) throw new Error(`tile ${coords.z}/${coords.x}/${coords.y}: HTTP ${res.status}`);
        return URL.createObjectURL(await res.blob());
      })
      .then((url) => {
        const live = () => this._map && !abort.signal.aborted; // a tile finishing after its layer left the map
        tile.onload = () => {
          if (url) URL.revokeObjectURL(url);
          if (live()) done(null, tile);
        };
        tile.onerror = () => live() && done(new Error("unreadable tile"), tile);
        tile.src = url || EMPTY_TILE;
      })
      .catch((err) => {
        if (err.name !== "AbortError" && this._map) done(err, tile);
      });
    return tile;
  },
});

/** protomaps-leaflet's tile source contract (getZxy), over the back end's tile route with the session's headers. */
function vectorSource(template, headers) {
  return {
    async getZxy(z, x, y, signal) {
      const url = template.replace("{z}", z).replace("{x}", x).replace("{y}", y);
      const res = await fetch(url, { headers: headers(), signal });
      if (res.status === 204) return undefined;
      if (!res.ok) throw new Error(`vector tile ${z}/${x}/${y}: HTTP ${res.status}`);
      return { data: await res.arrayBuffer() };
    },
  };
}

const STYLE = [
  [/water|ocean|sea|lake|river/, { fill: "#1d4a68", line: "#2f6f96" }],
  [/land|earth|park|natural|wood|grass|forest|cover/, { fill: "#243326", line: "#35503a" }],
  [/building/, { fill: "#4a4f57", line: "#5d636c" }],
  [/road|transport|street|highway|rail/, { fill: "#8a8f98", line: "#c9c2a6" }],
  [/boundar|admin/, { fill: "transparent", line: "#8c6c9c" }],
];

function styleOf(layer) {
  const name = layer.toLowerCase();
  const found = STYLE.find(([re]) => re.test(name));
  return found ? found[1] : { fill: "#3a4550", line: "#7d8a96" };
}

/** Paint rules for every layer of a vector tile set: areas, lines and points coloured by the layer's name. */
export function vectorRules(layers, { CircleSymbolizer, GeomType, LineSymbolizer, PolygonSymbolizer }) {
  const rules = [];
  const ordered = [...layers].sort((a, b) => rank(a) - rank(b));
  for (const dataLayer of ordered) {
    const s = styleOf(dataLayer);
    rules.push(
      { dataLayer, symbolizer: new PolygonSymbolizer({ fill: s.fill, opacity: 0.85 }), filter: (z, f) => f.geomType === GeomType.Polygon },
      { dataLayer, symbolizer: new LineSymbolizer({ color: s.line, width: 1.5 }), filter: (z, f) => f.geomType === GeomType.Line },
      { dataLayer, symbolizer: new CircleSymbolizer({ radius: 2.5, fill: s.line }), filter: (z, f) => f.geomType === GeomType.Point },
    );
  }
  return rules;
}

function rank(layer) {
  const i = STYLE.findIndex(([re]) => re.test(layer.toLowerCase()));
  return [1, 0, 3, 4, 5][i] ?? 2; // land first, then water, then the rest, buildings, roads, boundaries on top
}

function boundsOf(info) {
  const [w, s, e, n] = info.bounds;
  return L.latLngBounds([s, w], [n, e]);
}

/** A Leaflet layer showing one of the back end's tile sets (the vector renderer is loaded only when needed). */
export async function tileSetLayer(info, api, pane) {
  const url = info.tiles; // same-origin path template, {z}/{x}/{y}
  const common = {
    bounds: boundsOf(info), minNativeZoom: info.min_zoom, maxNativeZoom: info.max_zoom, maxZoom: 22,
    minZoom: Math.max(0, info.min_zoom - BELOW_NATIVE_ZOOMS),
    className: "basemap-tiles", pane,
  };
  if (info.kind === "vector") {
    const protomaps = await import("protomaps-leaflet");
    const layer = protomaps.leafletLayer({
      ...common, url: vectorSource(url, () => api.headers()), maxDataZoom: info.max_zoom,
      paintRules: vectorRules(info.vector_layers.length ? info.vector_layers : ["features"], protomaps), labelRules: [],
      attribution: info.attribution || "",
    });
    // a tile painted after the layer left the map must not reach Leaflet (it reads the map it no longer has)
    const create = layer.createTile.bind(layer);
    layer.createTile = (coords, done) => create(coords, (err, tile) => layer._map && done(err, tile));
    return layer;
  }
  return new AuthTileLayer(url, () => api.headers(), common);
}

/**
 * The map's base layers (one shown: the grid, an offline map, or the online tile server) and orthophotos (each
 * on or off), listed in the layer control; the chosen base is kept in the settings.
 */
export class BaseLayers {
  constructor(view, api, settings) {
    this.view = view;
    this.api = api;
    this.settings = settings;
    this.map = view.map;
    this.bases = new Map(); // id -> {layer, name, attribution}
    this.orthos = new Map();
    this.problems = [];
    this.current = null;
    this.map.createPane("orthophotos").style.zIndex = 250;
    this.addBase(GRID, "Offline grid", new Graticule(), "Offline grid");
    this.setOnline(settings.get("tileUrl"));
    this.map.on("baselayerchange", (ev) => {
      const id = [...this.bases].find(([, b]) => b.layer === ev.layer)?.[0];
      if (id && id !== this.current) this.select(id, true);
    });
    settings.on("change", (changes) => {
      if ("tileUrl" in changes || "tileAttribution" in changes || "tileMaxZoom" in changes) {
        this.setOnline(settings.get("tileUrl"));
      }
    });
  }

  addBase(id, name, layer, attribution) {
    const old = this.bases.get(id);
    if (old) {
      this.view.control.removeLayer(old.layer);
      this.map.removeLayer(old.layer);
    }
    this.bases.set(id, { layer, name, attribution });
    this.view.control.addBaseLayer(layer, name);
  }

  /** The online tile server ({z}/{x}/{y} template) as a base layer; "" for none. */
  setOnline(url) {
    const was = this.current === ONLINE;
    if (this.bases.has(ONLINE)) {
      const b = this.bases.get(ONLINE);
      this.view.control.removeLayer(b.layer);
      this.map.removeLayer(b.layer);
      this.bases.delete(ONLINE);
    }
    if (url) {
      const layer = L.tileLayer(url, { maxZoom: 22, maxNativeZoom: this.settings.get("tileMaxZoom"), crossOrigin: true });
      this.addBase(ONLINE, "Online tiles", layer, this.settings.get("tileAttribution") || "Online tiles");
    }
    if (was || !this.current) this.select(this.preferred());
  }

  /** The base to show: the one chosen before when it still exists, else the first offline map, else online, else the grid. */
  preferred() {
    const saved = this.settings.get("baseLayer");
    if (saved && this.bases.has(saved)) return saved;
    const offline = [...this.bases.keys()].find((id) => id !== GRID && id !== ONLINE);
    return offline || (this.bases.has(ONLINE) ? ONLINE : GRID);
  }

  select(id, remember = false) {
    const next = this.bases.get(id);
    if (!next) return;
    for (const [other, b] of this.bases) if (other !== id && this.map.hasLayer(b.layer)) this.map.removeLayer(b.layer);
    if (!this.map.hasLayer(next.layer)) next.layer.addTo(this.map);
    this.current = id;
    const credits = new Set([next.attribution, ...this.orthoAttributions()].filter(Boolean));
    this.view.attribution.setText([...credits].join(" \u00b7 "));
    if (remember) this.settings.set({ baseLayer: id });
  }

  orthoAttributions() {
    return [...this.orthos.values()].filter((o) => this.map.hasLayer(o.layer)).map((o) => o.attribution);
  }

  /** Read the back end's tile sets; returns how many. */
  async load() {
    if (!this.api.has("/basemaps")) return 0;
    let page;
    try {
      page = await this.api.get("/basemaps");
    } catch (err) {
      console.warn("base layers unavailable", err.message);
      return 0;
    }
    this.problems = page.problems || [];
    for (const info of page.items || []) {
      if (info.source === "geotiff") {
        const layer = await tileSetLayer(info, this.api, "orthophotos");
        this.orthos.set(info.id, { layer, info, attribution: info.attribution });
        layer.addTo(this.map);
        this.view.control.addOverlay(layer, `Orthophoto: ${info.name}`);
      } else {
        this.addBase(info.id, info.name, await tileSetLayer(info, this.api, "tilePane"), info.attribution || info.name);
      }
    }
    this.select(this.preferred());
    return (page.items || []).length;
  }

  /** Bounds of every offline tile set (for a first view without assets). */
  extent() {
    const all = [...this.orthos.values()].map((o) => boundsOf(o.info));
    return all.length ? all.reduce((a, b) => a.extend(b)) : null;
  }
}
