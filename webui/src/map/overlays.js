// Overlays in and out: reference layers imported by officers (shown, never alerting), importing KML, KMZ and
// GeoJSON files as zones or reference layers, and exporting objects, tracks and zones of a time window.

import L from "./leaflet.js";
import { el } from "../core/dom.js";
import { positionNode } from "../ui/positions.js";

const MEDIA = { kml: "application/vnd.google-earth.kml+xml", kmz: "application/vnd.google-earth.kmz",
  geojson: "application/geo+json", json: "application/geo+json" };
const WINDOWS = [["3600", "last hour"], ["21600", "last 6 hours"], ["86400", "last 24 hours"], ["604800", "last 7 days"], ["", "everything"]];

/** A feature's popup: its name, its properties (text only) and, for points, its position. */
function featurePopup(feature, latlng) {
  const props = feature.properties || {};
  const rows = Object.entries(props)
    .filter(([k, v]) => k !== "name" && v !== null && v !== "" && typeof v !== "object")
    .slice(0, 12)
    .map(([k, v]) => el("tr", {}, el("th", { text: k }), el("td", { text: String(v) })));
  return el("div", { class: "feature-popup" }, el("strong", { text: props.name || feature.id || "feature" }),
    el("div", {}, positionNode(latlng.lat, latlng.lng)), rows.length ? el("table", {}, ...rows) : null);
}

export class Overlays {
  constructor(view, api, onMessage) {
    this.view = view;
    this.api = api;
    this.onMessage = onMessage;
    this.layers = new Map();
    this.dialog = this.buildDialog();
  }

  get available() {
    return this.api.has("/overlays");
  }

  /** Show every reference layer of the back end. */
  async load() {
    if (!this.available) return;
    try {
      const page = await this.api.get("/overlays");
      await Promise.all((page.items || []).map((item) => this.show(item)));
    } catch (err) {
      console.warn("reference layers unavailable", err.message);
    }
  }

  async show(item) {
    if (this.layers.has(item.id)) return;
    const collection = await this.api.get(`/overlays/${encodeURIComponent(item.id)}`);
    const layer = L.geoJSON(collection, {
      className: "reference-layer",
      pointToLayer: (f, latlng) => L.circleMarker(latlng, { radius: 5, className: "reference-point" }),
      onEachFeature: (f, l) => l.on("click", (ev) => {
        L.popup().setLatLng(ev.latlng).setContent(featurePopup(f, ev.latlng)).openOn(this.view.map);
      }),
    });
    this.layers.set(item.id, layer);
    this.view.overlay(layer, `Layer: ${item.name}`);
  }

  buildDialog() {
    const file = el("input", { attrs: { type: "file", id: "import-file", accept: ".kml,.kmz,.geojson,.json" } });
    const target = el("select", { attrs: { id: "import-target" } },
      el("option", { text: "Zones (each polygon alerts)", attrs: { value: "zones" } }),
      el("option", { text: "Reference layer (display only)", attrs: { value: "layer" } }));
    const name = el("input", { attrs: { id: "import-name", type: "text", maxlength: "100", placeholder: "from the file" } });
    const result = el("p", { class: "import-result", attrs: { id: "import-result", role: "status" } });
    const send = el("button", { text: "Import", attrs: { type: "submit", id: "import-submit" } });
    const since = el("select", { attrs: { id: "export-window" } },
      ...WINDOWS.map(([v, t]) => el("option", { text: t, attrs: { value: v } })));
    const format = el("select", { attrs: { id: "export-format" } },
      el("option", { text: "KML", attrs: { value: "kml" } }), el("option", { text: "GeoJSON", attrs: { value: "geojson" } }));
    const kinds = ["objects", "tracks", "zones"].map((k) => el("input", { attrs: { type: "checkbox", value: k, checked: true } }));
    const exportButton = el("button", { text: "Export", attrs: { type: "button", id: "export-submit" } });
    const close = el("button", { text: "Close", attrs: { type: "button" } });
    const importForm = el("form", { class: "import-form", attrs: { method: "dialog" } },
      el("h3", { text: "Import KML, KMZ or GeoJSON" }), el("label", { text: "File" }, file),
      el("label", { text: "As" }, target), el("label", { text: "Name" }, name), send, result);
    const exportForm = el("div", { class: "export-form" }, el("h3", { text: "Export" }),
      el("label", { text: "Objects and tracks seen" }, since), el("label", { text: "Format" }, format),
      el("div", {}, ...kinds.map((k) => el("label", { class: "inline" }, k, ` ${k.value}`))), exportButton);
    const dialog = el("dialog", { class: "overlays", attrs: { id: "overlays-dialog" } },
      el("h2", { text: "Overlays" }), importForm, exportForm, close);
    importForm.addEventListener("submit", (ev) => {
      ev.preventDefault();
      if (file.files.length) this.importFile(file.files[0], target.value, name.value.trim(), result);
    });
    exportButton.addEventListener("click", () => this.exportWindow(since.value, format.value,
      kinds.filter((k) => k.checked).map((k) => k.value)));
    close.addEventListener("click", () => dialog.close());
    document.body.append(dialog);
    return { dialog, send, importForm };
  }

  open(mayImport) {
    this.dialog.importForm.hidden = !mayImport;
    this.dialog.dialog.showModal();
  }

  async importFile(file, target, name, result) {
    const ext = file.name.split(".").pop().toLowerCase();
    const params = new URLSearchParams({ target });
    if (name) params.set("name", name);
    else if (target === "layer") params.set("name", file.name.replace(/\.[^.]+$/, "").slice(0, 100));
    result.textContent = "Importing\u2026";
    try {
      const res = await fetch(this.api.url(`/overlays/import?${params}`), {
        method: "POST", body: file, headers: this.api.headers({ "Content-Type": MEDIA[ext] || "application/octet-stream" }),
      });
      const body = await res.json().catch(() => ({}));
      if (!res.ok) {
        const details = (body.error && body.error.details) || [];
        const lines = details.slice(0, 5).map((d) => `${d.name || `feature ${d.feature + 1}`}: ${d.error}`);
        result.textContent = [`Refused: ${body.error ? body.error.message : `HTTP ${res.status}`}`, ...lines].join("\n");
        return;
      }
      const skipped = body.skipped.length ? `; ${body.skipped.length} left out (${body.skipped.map((s) => `${s.name}: ${s.error}`).slice(0, 3).join("; ")})` : "";
      if (body.target === "zones") {
        result.textContent = `${body.zones.length} zone${body.zones.length === 1 ? "" : "s"} imported${skipped}`;
      } else {
        await this.show(body.layer);
        result.textContent = `Layer ${body.layer.name} imported: ${body.layer.feature_count} features${skipped}`;
        const [w, s, e, n] = body.layer.bounds;
        this.view.map.fitBounds([[s, w], [n, e]], { maxZoom: 17, animate: false });
      }
      this.onMessage(result.textContent);
    } catch (err) {
      result.textContent = `Import failed: ${err.message}`;
    }
  }

  async exportWindow(seconds, format, include) {
    if (!include.length) {
      this.onMessage("Choose at least one of objects, tracks, zones");
      return;
    }
    const params = { format, include };
    if (seconds) params.start = new Date(Date.now() - Number(seconds) * 1000).toISOString();
    try {
      const res = await this.api.get("/overlays/export", params, { raw: true });
      const blob = await res.blob();
      const disposition = res.headers.get("Content-Disposition") || "";
      const match = /filename="([^"]+)"/.exec(disposition);
      const link = el("a", { attrs: { href: URL.createObjectURL(blob), download: match ? match[1] : `inus-export.${format}` } });
      document.body.append(link);
      link.click();
      link.remove();
      setTimeout(() => URL.revokeObjectURL(link.href), 10_000);
      this.onMessage(`Exported ${include.join(", ")} as ${format.toUpperCase()}`);
    } catch (err) {
      this.onMessage(`Export failed: ${err.message}`);
    }
  }
}
