// The top menu: camera, zoom, tracker, point mode, stop track, zones, settings, help, user.

import { el } from "../core/dom.js";

export const ZOOMS = [1, 1.5, 2, 3, 4, 6, 8, 12, 16, 24, 30];
/** The zoom level `dir` steps (1 in, -1 out) from `z` among ZOOMS (from the nearest level). */
export function nextZoom(z, dir) {
  const i = ZOOMS.indexOf(nearestZoom(z));
  return ZOOMS[Math.min(ZOOMS.length - 1, Math.max(0, i + dir))];
}

/** The level of ZOOMS nearest to `z`. */
export function nearestZoom(z) {
  return ZOOMS.reduce((a, b) => (Math.abs(b - z) < Math.abs(a - z) ? b : a));
}

export const TRACKERS = ["CSRT", "KCF", "MIL", "MOSSE", "MedianFlow", "Boosting", "TLD", "GOTURN", "DaSiamRPN", "Nano", "ViT"];

export class TopMenu {
  constructor(root, settings, handlers) {
    this.handlers = handlers;
    this.camera = el("select", { attrs: { id: "camera-select", "aria-label": "Camera" } },
      el("option", { attrs: { value: "" }, text: "\u2014 camera \u2014" }));
    this.camera.addEventListener("change", () => handlers.camera(this.camera.value));
    this.zoom = el("select", { class: "cmd", attrs: { id: "zoom-select", "aria-label": "Zoom" } },
      ...ZOOMS.map((z) => el("option", { attrs: { value: String(z) }, text: `${z}\u00d7` })));
    this.zoom.addEventListener("change", () => handlers.zoom(Number(this.zoom.value)));
    this.tracker = el("select", { class: "cmd", attrs: { id: "tracker-select", "aria-label": "Tracker" } },
      ...TRACKERS.map((t) => el("option", { attrs: { value: t }, text: t })));
    this.tracker.value = settings.get("tracker");
    this.tracker.addEventListener("change", () => settings.set({ tracker: this.tracker.value }));
    this.point = el("button", { class: "cmd toggle", text: "Point", title: "Point the camera (p)",
      attrs: { type: "button", id: "point-mode", "aria-pressed": "false" } });
    this.point.addEventListener("click", () => handlers.pointMode());
    this.stop = el("button", { class: "cmd", text: "Stop track", title: "Stop the newest track (x)",
      attrs: { type: "button", id: "stop-track" } });
    this.stop.addEventListener("click", () => handlers.stopTrack());
    this.zones = el("button", { class: "cmd", text: "New zone", title: "Draw a zone (z)",
      attrs: { type: "button", id: "zone-new", hidden: true } });
    this.zones.addEventListener("click", () => handlers.newZone());
    this.user = el("span", { class: "user", attrs: { id: "user" } });
    const settingsBtn = el("button", { text: "Settings", attrs: { type: "button", id: "settings-open" } });
    settingsBtn.addEventListener("click", () => handlers.settings());
    const help = el("button", { text: "?", title: "Keyboard shortcuts", attrs: { type: "button", id: "help-open" } });
    help.addEventListener("click", () => handlers.help());
    const logout = el("button", { text: "Log out", attrs: { type: "button", id: "logout" } });
    logout.addEventListener("click", () => handlers.logout());
    this.commands = [this.zoom, this.tracker, this.point, this.stop, this.zones];
    root.append(
      el("span", { class: "brand", text: "INUS" }),
      el("label", { class: "menu-item", text: "Camera " }, this.camera),
      el("label", { class: "menu-item", text: "Zoom " }, this.zoom),
      el("label", { class: "menu-item", text: "Tracker " }, this.tracker),
      this.point, this.stop, this.zones,
      el("span", { class: "spacer" }),
      this.user, settingsBtn, help, logout,
    );
  }

  /** Fill the camera list from `cameras` ({asset, camera, info}); keep the selection. */
  setCameras(cameras, selected) {
    const want = cameras.map((c) => `${c.asset}/${c.camera}`);
    const have = [...this.camera.options].slice(1).map((o) => o.value);
    if (want.join("|") !== have.join("|")) {
      this.camera.replaceChildren(
        el("option", { attrs: { value: "" }, text: "\u2014 camera \u2014" }),
        ...cameras.map((c) => el("option", { attrs: { value: `${c.asset}/${c.camera}` }, text: `${c.asset} / ${c.camera} (${c.info.modality})` })),
      );
    }
    this.camera.value = selected || "";
  }

  /** Show zoom `z` (the nearest of the menu's levels); a value that is not a number changes nothing. */
  setZoom(z) {
    if (typeof z !== "number") return;
    this.zoom.value = String(nearestZoom(z));
  }

  /** The zoom level shown. */
  get zoomLevel() {
    return Number(this.zoom.value);
  }

  /** The logged-in user; the command controls are enabled only when they `mayCommand`. */
  setUser(user, mayCommand) {
    this.user.textContent = user ? `${user.username} (${user.role})` : "";
    for (const c of this.commands) c.disabled = !mayCommand;
  }

  /** Show the "New zone" button (where the back end has zones). */
  showZones(on) {
    this.zones.hidden = !on;
  }

  setPointMode(on) {
    this.point.classList.toggle("active", on);
    this.point.setAttribute("aria-pressed", String(on));
  }
}
