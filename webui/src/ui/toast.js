// A short message at the bottom of the screen (refusals, zone drawing hints), hidden after a while.

export const TOAST_MS = 5000;

export class Toast {
  constructor(node, durationMs = TOAST_MS) {
    this.node = node;
    this.durationMs = durationMs;
    this.timer = null;
  }

  /** Show `text`, replacing any message still on screen. */
  show(text) {
    this.node.textContent = text;
    this.node.hidden = false;
    clearTimeout(this.timer);
    this.timer = setTimeout(() => (this.node.hidden = true), this.durationMs);
  }
}
