// Replay time maths: the timeline's visible window, recorded spans, clip planning and the clip clock.
// Pure functions and small value classes (no DOM), so the node tests cover them.

/** A visible window of `spanMs` ending at `endMs`; maps times to x on a bar `width` px wide and back. */
export class TimeWindow {
  constructor(endMs, spanMs, { minSpanMs = 10e3, maxSpanMs = 24 * 3600e3 } = {}) {
    this.minSpanMs = minSpanMs;
    this.maxSpanMs = maxSpanMs;
    this.spanMs = clamp(spanMs, minSpanMs, maxSpanMs);
    this.endMs = endMs;
  }

  get startMs() {
    return this.endMs - this.spanMs;
  }

  /** The x (px, may fall outside [0, width]) of time `t`. */
  x(t, width) {
    return ((t - this.startMs) / this.spanMs) * width;
  }

  /** The time at x (px). */
  time(x, width) {
    return this.startMs + (x / width) * this.spanMs;
  }

  /** Zoom by `factor` (< 1 in, > 1 out) keeping time `aroundMs` at the same x; never past `latestMs`. */
  zoom(factor, aroundMs, latestMs = Infinity) {
    const span = clamp(this.spanMs * factor, this.minSpanMs, this.maxSpanMs);
    const share = (aroundMs - this.startMs) / this.spanMs;
    this.endMs = Math.min(latestMs, aroundMs + (1 - share) * span);
    this.spanMs = span;
  }

  /** Move by `deltaMs` (negative: earlier), never past `latestMs`. */
  scroll(deltaMs, latestMs = Infinity) {
    this.endMs = Math.min(latestMs, this.endMs + deltaMs);
  }

  /** Keep `t` in view: move the window so it shows `t` with `marginShare` of the span after it. */
  reveal(t, marginShare = 0.1) {
    if (t >= this.startMs && t <= this.endMs - marginShare * this.spanMs) return false;
    this.endMs = t + marginShare * this.spanMs;
    return true;
  }

  contains(t) {
    return t >= this.startMs && t <= this.endMs;
  }
}

function clamp(v, lo, hi) {
  return Math.min(hi, Math.max(lo, v));
}

/**
 * Recorded spans of a segment list (items with `start`/`end` ISO times, oldest first) within [startMs, endMs]:
 * segments closer than `joinMs` are merged (one span of continuous recording); each span is {startMs, endMs}.
 */
export function recordedSpans(segments, startMs, endMs, joinMs = 1000) {
  const spans = [];
  const sorted = segments.map((s) => ({ startMs: Date.parse(s.start), endMs: Date.parse(s.end) }))
    .filter((s) => s.endMs > startMs && s.startMs < endMs)
    .sort((a, b) => a.startMs - b.startMs);
  for (const s of sorted) {
    const last = spans[spans.length - 1];
    if (last && s.startMs - last.endMs <= joinMs) last.endMs = Math.max(last.endMs, s.endMs);
    else spans.push({ ...s });
  }
  for (const s of spans) {
    s.startMs = Math.max(s.startMs, startMs);
    s.endMs = Math.min(s.endMs, endMs);
  }
  return spans;
}

/**
 * Where replay from `t` can start in `spans`: `t` itself inside a span, else the start of the next span
 * (a click in a gap plays what was recorded next), else null (nothing recorded at or after `t`).
 */
export function playableFrom(spans, t) {
  for (const s of spans) {
    if (t < s.startMs) return s.startMs;
    if (t < s.endMs) return t;
  }
  return null;
}

/** The clip to fetch for replay from `atMs`: from `leadMs` before it, `lengthMs` long: {startMs, endMs}. */
export function clipRange(atMs, { lengthMs = 30e3, leadMs = 0 } = {}) {
  const startMs = Math.floor(atMs - leadMs);
  return { startMs, endMs: startMs + lengthMs + leadMs };
}

/** The clip after one that was asked for up to `endMs`: it starts there (its keyframe may be earlier). */
export function nextClipRange(endMs, lengthMs = 30e3) {
  return { startMs: endMs, endMs: endMs + lengthMs };
}

/** Whether the next clip should be fetched now: the frame shown is within `aheadMs` of the clip's end. */
export function prefetchDue(frameMs, clipEndMs, aheadMs = 10e3) {
  return frameMs >= clipEndMs - aheadMs;
}

/**
 * A fetched clip's clock: its first frame was captured at `startMs` (the X-Clip-Start header) and sits at media
 * time `firstMediaS` (0 for the remuxed MP4), so a frame's capture time is startMs + (mediaTime - first) s.
 */
export class ClipClock {
  constructor(startMs, firstMediaS = 0) {
    this.startMs = startMs;
    this.firstMediaS = firstMediaS;
  }

  /** Capture time (epoch ms) of the frame at media time `mediaS`. */
  captureMs(mediaS) {
    return this.startMs + (mediaS - this.firstMediaS) * 1000;
  }

  /** Media time (s) of capture time `t`, never before the clip's first frame. */
  mediaTime(t) {
    return Math.max(this.firstMediaS, this.firstMediaS + (t - this.startMs) / 1000);
  }
}

/**
 * Position at time `t` along a path of points `[{lat, lon, t}]` (oldest first): linear between the two points
 * around `t`; null outside the path (before its first point or more than `holdMs` after its last).
 */
export function positionAt(points, t, holdMs = 1000) {
  if (!points.length || t < points[0].t) return null;
  const last = points[points.length - 1];
  if (t >= last.t) return t - last.t <= holdMs ? { lat: last.lat, lon: last.lon } : null;
  let lo = 0;
  let hi = points.length - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (points[mid].t <= t) lo = mid;
    else hi = mid;
  }
  const a = points[lo];
  const b = points[hi];
  const k = b.t === a.t ? 0 : (t - a.t) / (b.t - a.t);
  return { lat: a.lat + (b.lat - a.lat) * k, lon: a.lon + (b.lon - a.lon) * k };
}

/** The paths of an objects GeoJSON (GET .../recordings/{asset}/{camera}/objects): [{id, label, points}]. */
export function objectPaths(geojson) {
  const out = [];
  for (const f of (geojson && geojson.features) || []) {
    const p = f.properties || {};
    const coords = f.geometry.type === "Point" ? [f.geometry.coordinates] : f.geometry.coordinates;
    const times = p.times && p.times.length === coords.length ? p.times.map(Date.parse) : [Date.parse(p.first_seen)];
    const points = coords.slice(0, times.length).map(([lon, lat], i) => ({ lat, lon, t: times[i] }));
    out.push({ id: p.object_id, label: p.label, points });
  }
  return out;
}
