// Display <-> camera image coordinates for a video drawn with object-fit: contain (letterboxed).

/** The rectangle (element px) the picture occupies inside an element of `elW` x `elH`. */
export function contentRect(elW, elH, picW, picH) {
  if (!(elW > 0 && elH > 0 && picW > 0 && picH > 0)) return { x: 0, y: 0, w: elW, h: elH };
  const s = Math.min(elW / picW, elH / picH);
  const w = picW * s, h = picH * s;
  return { x: (elW - w) / 2, y: (elH - h) / 2, w, h };
}

/** A point in element px to image px of a `frameW` x `frameH` camera image (clamped to the image). */
export function toImage(px, py, rect, frameW, frameH) {
  const u = ((px - rect.x) / rect.w) * frameW;
  const v = ((py - rect.y) / rect.h) * frameH;
  return { u: Math.min(Math.max(u, 0), frameW), v: Math.min(Math.max(v, 0), frameH) };
}

/** An image-px box to element px. */
export function toDisplay(box, rect, frameW, frameH) {
  const sx = rect.w / frameW, sy = rect.h / frameH;
  return { x: rect.x + box.x1 * sx, y: rect.y + box.y1 * sy, w: (box.x2 - box.x1) * sx, h: (box.y2 - box.y1) * sy };
}

/** Two dragged element-px corners to an ordered image-px box, or null when it is under `minPx` image px. */
export function dragToBox(a, b, rect, frameW, frameH, minPx = 4) {
  const p = toImage(a.x, a.y, rect, frameW, frameH);
  const q = toImage(b.x, b.y, rect, frameW, frameH);
  const box = {
    x1: Math.min(p.u, q.u),
    y1: Math.min(p.v, q.v),
    x2: Math.max(p.u, q.u),
    y2: Math.max(p.v, q.v),
  };
  if (box.x2 - box.x1 < minPx || box.y2 - box.y1 < minPx) return null;
  return box;
}
