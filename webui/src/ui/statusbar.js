// The status bar: coloured boxes (green normal, red alert and pulsing, amber warning, blue information).

import { el, setText } from "../core/dom.js";

export const LEVELS = ["ok", "alert", "warn", "info"];

export class StatusBar {
  constructor(root, onClick) {
    this.root = root;
    this.onClick = onClick;
    this.boxes = new Map();
  }

  /** Set box `key` (created in order of first use) to `level` with `text` and a tooltip. */
  set(key, level, text, title = "") {
    let b = this.boxes.get(key);
    if (!b) {
      b = el("button", {
        class: "status-box",
        attrs: { type: "button", "data-key": key },
        on: { click: () => this.onClick(key) },
      });
      this.boxes.set(key, b);
      this.root.append(b);
    }
    for (const l of LEVELS) b.classList.toggle(`status-${l}`, l === level);
    setText(b, text);
    b.title = title;
    b.setAttribute("aria-label", `${text}: ${level}${title ? `, ${title}` : ""}`);
  }

  remove(key) {
    const b = this.boxes.get(key);
    if (b) {
      b.remove();
      this.boxes.delete(key);
    }
  }

  keys() {
    return [...this.boxes.keys()];
  }
}
