// Positions in the interface: shown in the format chosen in the settings and copied with one click.
//
// Every position is a `.coords` button carrying its latitude and longitude; a change of format rewrites them
// all, and a click on one copies its text (the click goes no further: a row under it is not selected).

import { el } from "../core/dom.js";
import { latlon, setPositionFormat } from "../core/format.js";

/** A copyable position. */
export function positionNode(lat, lon) {
  const node = el("button", { class: "coords", title: "Copy", attrs: { type: "button" } });
  setPosition(node, lat, lon);
  return node;
}

/** Move a position node to (lat, lon). */
export function setPosition(node, lat, lon) {
  node.dataset.lat = String(lat);
  node.dataset.lon = String(lon);
  const text = latlon(lat, lon);
  if (node.textContent !== text) node.textContent = text;
}

/** Put `text` on the clipboard (the Clipboard API where the page may use it, else a selected text area). */
export async function copyText(text) {
  if (navigator.clipboard && window.isSecureContext) {
    try {
      await navigator.clipboard.writeText(text);
      return true;
    } catch {
      // fall back to the selection below
    }
  }
  const area = el("textarea", { attrs: { readonly: true, "aria-hidden": "true" }, class: "copy-buffer" });
  area.value = text;
  document.body.append(area);
  area.select();
  try {
    return document.execCommand("copy");
  } finally {
    area.remove();
  }
}

/** Follow the coordinate format setting and copy positions on click; `onMessage` tells the officer. */
export function bindPositions(settings, onMessage) {
  const apply = () => {
    setPositionFormat(settings.get("coordinateFormat"));
    for (const node of document.querySelectorAll(".coords[data-lat]")) {
      setPosition(node, Number(node.dataset.lat), Number(node.dataset.lon));
    }
  };
  apply();
  settings.on("change", (changes) => {
    if ("coordinateFormat" in changes) apply();
  });
  document.addEventListener(
    "click",
    async (ev) => {
      const node = ev.target instanceof Element ? ev.target.closest(".coords") : null;
      if (!node) return;
      ev.stopPropagation();
      ev.preventDefault();
      const text = node.textContent;
      onMessage((await copyText(text)) ? `Copied ${text}` : `Could not copy ${text}`);
    },
    true,
  );
}
