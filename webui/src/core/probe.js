// Render instrumentation read by the end-to-end tests and bench/e2e.py: window.__inusRendered.
//
// Each entry says what was drawn (kind: "marker", "box", "list"), its id, the capture time of the data
// (epoch ms) and when it reached the screen (epoch ms, taken in the next animation frame after the DOM or
// canvas change). The array is capped so that a workstation left open for hours does not grow.

const MAX = 5000;
const entries = [];
window.__inusRendered = entries;

/** Record that `kind`/`id` captured at `captureMs` is on screen (stamped on the next frame). */
export function rendered(kind, id, captureMs) {
  requestAnimationFrame(() => {
    entries.push({ kind, id, capture_ms: captureMs, at_ms: Date.now() });
    if (entries.length > MAX) entries.splice(0, entries.length - MAX);
  });
}
