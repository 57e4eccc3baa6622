// Dialogs: login, settings and keyboard help (native <dialog>, text only).

import { FORMATS, FORMAT_NAMES } from "../core/coords.js";
import { el } from "../core/dom.js";

export const SHORTCUTS = [
  ["?", "Show or hide this help"],
  ["/", "Filter the event list"],
  ["j / k", "Select the next / previous event"],
  ["Enter or f", "Focus the selected event on the map"],
  ["c", "Watch the next camera"],
  ["+ / -", "Zoom the camera in / out"],
  ["p", "Point mode: the next click on the video or map points the camera"],
  ["x", "Stop the newest track of the camera shown"],
  ["a", "Focus the asset of the camera shown"],
  ["Shift+A", "Acknowledge the oldest open alert"],
  ["z", "Draw a new zone on the map (Enter finishes, Escape cancels)"],
  ["m", "Measure: click two points for distance and true / magnetic bearing"],
  ["g", "Go to: type MGRS, UTM, lat lon (decimal or DMS) or an asset name"],
  ["Escape", "Cancel drawing, leave point mode, close dialogs"],
];

export function loginDialog(api, onDone) {
  const user = el("input", { attrs: { name: "username", autocomplete: "username", required: true, id: "login-user" } });
  const pass = el("input", {
    attrs: { name: "password", type: "password", autocomplete: "current-password", required: true, id: "login-pass" },
  });
  const error = el("p", { class: "error", attrs: { role: "alert", id: "login-error" } });
  const button = el("button", { text: "Log in", attrs: { type: "submit", id: "login-submit" } });
  const form = el("form", { class: "login-form", attrs: { method: "dialog" } },
    el("h1", { text: "INUS workstation" }),
    el("label", { text: "User" }, user),
    el("label", { text: "Password" }, pass),
    error,
    button,
  );
  const dialog = el("dialog", { class: "login", attrs: { id: "login" } }, form);
  dialog.addEventListener("cancel", (ev) => ev.preventDefault());
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    button.disabled = true;
    error.textContent = "";
    try {
      await api.login(user.value, pass.value);
      pass.value = "";
      dialog.close();
      onDone();
    } catch (err) {
      error.textContent = err.status === 401 ? "Wrong user name or password" : err.message;
    } finally {
      button.disabled = false;
    }
  });
  document.body.append(dialog);
  return dialog;
}

const FIELDS = [
  ["coordinateFormat", "Coordinates shown as", "select", FORMATS.map((f) => [f, FORMAT_NAMES[f]])],
  ["rangeRingsM", "Range rings (m, comma-separated)", "list"],
  ["tileUrl", "Online tile server URL ({z}/{x}/{y}; offline layers need none)", "text"],
  ["tileAttribution", "Tile attribution", "text"],
  ["tileMaxZoom", "Tile server's highest zoom", "number"],
  ["groundAltM", "Ground altitude for footprints without home altitude (m)", "number"],
  ["footprintMaxRangeM", "Footprint range limit (m)", "number"],
  ["defaultHfovDeg", "Horizontal FOV when telemetry has none (deg)", "number"],
  ["videoDelayMs", "Video delay so boxes keep up (ms)", "number"],
  ["boxHoldMs", "How long a box stays after its frame (ms)", "number"],
  ["clockOffsetMs", "Clock offset of the video's capture times (ms)", "number"],
];

export function settingsDialog(settings) {
  const inputs = new Map();
  const rows = FIELDS.map(([key, label, type, options]) => {
    const input = type === "select"
      ? el("select", { attrs: { name: key, id: `set-${key}` } }, ...options.map(([v, t]) => el("option", { text: t, attrs: { value: v } })))
      : el("input", { attrs: { name: key, type: type === "list" ? "text" : type, step: type === "number" ? "any" : null, id: `set-${key}` } });
    input.dataset.kind = type;
    inputs.set(key, input);
    return el("label", { text: label }, input);
  });
  const save = el("button", { text: "Save", attrs: { type: "submit" } });
  const reset = el("button", { text: "Defaults", attrs: { type: "button" } });
  const close = el("button", { text: "Close", attrs: { type: "button" } });
  const form = el("form", { class: "settings-form", attrs: { method: "dialog" } },
    el("h2", { text: "Settings" }), ...rows, el("div", { class: "buttons" }, save, reset, close));
  const dialog = el("dialog", { class: "settings", attrs: { id: "settings" } }, form);
  const fill = () => {
    for (const [key, input] of inputs) {
      const value = settings.get(key);
      input.value = Array.isArray(value) ? value.join(", ") : value ?? "";
    }
  };
  form.addEventListener("submit", (ev) => {
    ev.preventDefault();
    const changes = {};
    for (const [key, input] of inputs) {
      const kind = input.dataset.kind;
      if (kind === "list") {
        const values = input.value.split(/[,\s]+/).map(Number).filter((v) => Number.isFinite(v) && v > 0);
        changes[key] = values.length ? values.sort((a, b) => a - b).slice(0, 12) : settings.get(key);
      } else {
        changes[key] = kind === "number" ? Number(input.value) : input.value.trim();
      }
    }
    settings.set(changes);
    dialog.close();
  });
  reset.addEventListener("click", () => {
    settings.reset();
    fill();
  });
  close.addEventListener("click", () => dialog.close());
  document.body.append(dialog);
  return {
    open() {
      fill();
      dialog.showModal();
    },
    dialog,
  };
}

export function helpDialog() {
  const table = el("table", { class: "shortcuts" },
    ...SHORTCUTS.map(([k, t]) => el("tr", {}, el("th", {}, el("kbd", { text: k })), el("td", { text: t }))));
  const close = el("button", { text: "Close", attrs: { type: "button" } });
  const dialog = el("dialog", { class: "help", attrs: { id: "help" } }, el("h2", { text: "Keyboard shortcuts" }),
    table, close);
  close.addEventListener("click", () => dialog.close());
  document.body.append(dialog);
  return {
    toggle() {
      if (dialog.open) dialog.close();
      else dialog.showModal();
    },
    dialog,
  };
}
