// The offline base layer: a dark background with a latitude/longitude graticule drawn on canvas tiles.
// It needs no server, so the map stays usable (positions, distances, shapes) on an air-gapped network.

import L from "./leaflet.js";

/** Grid spacing (degrees) for a zoom level: one or two lines across a 256 px tile. */
export function spacingFor(zoom) {
  const steps = [30, 10, 5, 2, 1, 0.5, 0.2, 0.1, 0.05, 0.02, 0.01, 0.005, 0.002, 0.001, 0.0005, 0.0002, 0.0001];
  const tileDeg = 360 / 2 ** zoom;
  return steps.find((s) => s <= tileDeg / 1.5) || steps[steps.length - 1];
}

function label(value, step, positive, negative) {
  const digits = Math.max(0, Math.ceil(-Math.log10(step)));
  return `${Math.abs(value).toFixed(digits)}\u00b0${value >= 0 ? positive : negative}`;
}

export const Graticule = L.GridLayer.extend({
  options: { tileSize: 256, className: "graticule", maxZoom: 22 },

  /** Drawn at once; reported ready on the next frame unless the layer left the map meanwhile (base switched). */
  createTile(coords, done) {
    const tile = document.createElement("canvas");
    const size = this.getTileSize();
    tile.width = size.x;
    tile.height = size.y;
    const ctx = tile.getContext("2d");
    ctx.fillStyle = "#0e1620";
    ctx.fillRect(0, 0, size.x, size.y);
    const map = this._map;
    const nw = coords.scaleBy(size);
    const se = nw.add(size);
    const a = map.unproject(nw, coords.z);
    const b = map.unproject(se, coords.z);
    const step = spacingFor(coords.z);
    ctx.strokeStyle = "#233447";
    ctx.fillStyle = "#51677f";
    ctx.lineWidth = 1;
    ctx.font = "10px sans-serif";
    for (let lon = Math.ceil(a.lng / step) * step; lon <= b.lng; lon += step) {
      const x = map.project([a.lat, lon], coords.z).x - nw.x;
      ctx.beginPath();
      ctx.moveTo(Math.round(x) + 0.5, 0);
      ctx.lineTo(Math.round(x) + 0.5, size.y);
      ctx.stroke();
      if (coords.y % 3 === 0 && x < size.x - 64) ctx.fillText(label(lon, step, "E", "W"), x + 3, 12);
    }
    for (let lat = Math.ceil(b.lat / step) * step; lat <= a.lat; lat += step) {
      const y = map.project([lat, a.lng], coords.z).y - nw.y;
      ctx.beginPath();
      ctx.moveTo(0, Math.round(y) + 0.5);
      ctx.lineTo(size.x, Math.round(y) + 0.5);
      ctx.stroke();
      if (coords.x % 3 === 0 && y > 14) ctx.fillText(label(lat, step, "N", "S"), 3, y - 3);
    }
    L.Util.requestAnimFrame(() => this._map && done(null, tile));
    return tile;
  },
});
