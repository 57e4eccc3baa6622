// Assets on the map: a heading-rotated icon per asset and each camera's ground footprint: the corners the
// sensor reports (MISB ST 0601) for the asset's first camera when its telemetry carries them, else the
// footprint computed from the camera's pose (its newest frame pose, else the asset's telemetry).

import L from "./leaflet.js";
import { cameraFootprint, heightAboveGround, verticalFov } from "../core/geo.js";
import { age } from "../core/format.js";

const SVG = "http://www.w3.org/2000/svg";
/** A camera's footprint is redrawn from frame poses at most this often (ms); frames come at 5 a second. */
export const FOOTPRINT_MIN_MS = 500;
const SHAPES = {
  uav: "M12 2 L19 20 L12 16 L5 20 Z",
  usv: "M12 2 L17 9 L17 21 L7 21 L7 9 Z",
  fixed_camera: "M5 8 H15 V16 H5 Z M15 10 L20 7 V17 L15 14 Z",
};

function iconNode(kind) {
  const wrap = document.createElement("div");
  wrap.className = "asset-icon-inner";
  const svg = document.createElementNS(SVG, "svg");
  svg.setAttribute("viewBox", "0 0 24 24");
  svg.setAttribute("width", "28");
  svg.setAttribute("height", "28");
  const path = document.createElementNS(SVG, "path");
  path.setAttribute("d", SHAPES[kind] || SHAPES.uav);
  svg.append(path);
  wrap.append(svg);
  return wrap;
}

/** The pose a camera's footprint is drawn from: its newest frame pose, else the asset's telemetry. */
function cameraPose(asset, cameraPoses, camera) {
  const fromFrame = cameraPoses.get(`${asset.name}/${camera}`);
  if (fromFrame) return fromFrame;
  const t = asset.telemetry;
  if (!t) return null;
  return { position: t.position, platform: t.platform, gimbal: t.gimbal, camera: t.camera };
}

export class AssetLayer {
  constructor(view, state, settings, onSelect) {
    this.view = view;
    this.state = state;
    this.settings = settings;
    this.onSelect = onSelect;
    this.markers = L.layerGroup();
    this.footprints = L.layerGroup();
    this.byAsset = new Map();
    this.cameraPoses = new Map();
    this.poseDrawnAt = new Map();
    view.overlay(this.footprints, "Camera footprints");
    view.overlay(this.markers, "Assets");
    state.on("asset", (a) => this.update(a));
  }

  /** A frame's pose (from a Detections message) for one camera: newest wins, drawn at most every FOOTPRINT_MIN_MS. */
  framePose(frame, now = performance.now()) {
    if (!frame.pose) return;
    const key = `${frame.asset}/${frame.camera}`;
    if (now - (this.poseDrawnAt.get(key) ?? -Infinity) < FOOTPRINT_MIN_MS) return;
    this.poseDrawnAt.set(key, now);
    this.cameraPoses.set(key, frame.pose);
    const a = this.state.assets.get(frame.asset);
    if (a) this.drawFootprints(a);
  }

  entry(a) {
    let e = this.byAsset.get(a.name);
    if (!e) {
      const node = iconNode(a.status ? a.status.kind : "uav");
      node.dataset.asset = a.name;
      const icon = L.divIcon({ html: node, className: "asset-icon", iconSize: [28, 28], iconAnchor: [14, 14] });
      const marker = L.marker([0, 0], { icon, keyboard: false, riseOnHover: true });
      const tip = document.createElement("div");
      marker.bindTooltip(tip, { direction: "right", offset: [14, 0], permanent: true, className: "asset-label" });
      marker.on("click", () => this.onSelect(a.name));
      e = { marker, node, tip, polygons: new Map(), kind: null, added: false };
      this.byAsset.set(a.name, e);
    }
    return e;
  }

  update(a) {
    const t = a.telemetry;
    if (!t) return;
    const e = this.entry(a);
    const kind = a.status ? a.status.kind : "uav";
    if (kind !== e.kind) {
      e.kind = kind;
      const path = e.node.querySelector("path");
      path.setAttribute("d", SHAPES[kind] || SHAPES.uav);
    }
    e.marker.setLatLng([t.position.lat, t.position.lon]);
    const yaw = t.platform ? t.platform.yaw_deg : 0;
    e.node.style.transform = `rotate(${yaw}deg)`;
    const offline = a.status && a.status.state === "offline";
    e.node.classList.toggle("offline", Boolean(offline));
    e.tip.textContent = `${a.name} \u00b7 ${age(a.lastTelemetryMs)}`;
    if (!e.added) {
      e.marker.addTo(this.markers);
      e.added = true;
    }
    const withVideo = ((a.status && a.status.cameras) || []).some((c) => c.whep_url);
    this.view.firstView(t.position.lat, t.position.lon, withVideo);
    this.drawFootprints(a);
  }

  drawFootprints(a) {
    const e = this.entry(a);
    const cams = (a.status && a.status.cameras) || [];
    const names = cams.length ? cams.map((c) => c.camera) : [];
    const groundAlt = this.settings.get("groundAltM");
    const home = a.telemetry ? a.telemetry.home_alt_m : undefined;
    const reported = a.telemetry ? a.telemetry.frame_corners : null;
    for (const name of names) {
      const info = cams.find((c) => c.camera === name);
      const pose = cameraPose(a, this.cameraPoses, name);
      let drawn = null;
      if (pose) {
        const state = pose.camera || {};
        const hfov = state.hfov_deg || this.settings.get("defaultHfovDeg");
        const vfov = state.vfov_deg || verticalFov(hfov, info.width, info.height);
        const h = heightAboveGround(pose.position, home, groundAlt);
        const sensorCorners = name === names[0] ? reported : null;
        drawn = cameraFootprint(pose, sensorCorners, hfov, vfov, h, this.settings.get("footprintMaxRangeM"));
      }
      let poly = e.polygons.get(name);
      if (!drawn) {
        if (poly) {
          this.footprints.removeLayer(poly);
          e.polygons.delete(name);
        }
        continue;
      }
      const className = `footprint footprint-${info.modality} footprint-${drawn.source}`;
      if (!poly) {
        poly = L.polygon(drawn.corners, { className, interactive: false });
        poly.addTo(this.footprints);
        e.polygons.set(name, poly);
      } else {
        poly.setLatLngs(drawn.corners);
      }
      const path = poly.getElement();
      if (path) {
        path.classList.toggle("footprint-reported", drawn.source === "reported");
        path.classList.toggle("footprint-computed", drawn.source === "computed");
      }
    }
    for (const [name, poly] of e.polygons) {
      if (!names.includes(name)) {
        this.footprints.removeLayer(poly);
        e.polygons.delete(name);
      }
    }
  }

  /** Refresh labels (telemetry age) without new data. */
  tick() {
    for (const [name, e] of this.byAsset) {
      const a = this.state.assets.get(name);
      if (a) e.tip.textContent = `${a.name} \u00b7 ${age(a.lastTelemetryMs)}`;
    }
  }
}
