// Boxes held by capture time so the overlay can draw, for each displayed frame, the boxes of that frame.

/**
 * Entries (one per key and capture time) kept for `horizonMs`; `at(frameMs)` gives, for every key, the
 * newest entry captured no later than `frameMs + leadMs` and no earlier than `frameMs - holdMs`.
 * An entry with no box (a lost or stopped track) hides that key from then on.
 */
export class BoxTimeline {
  constructor({ horizonMs = 5000, maxPerKey = 64, maxKeys = 256 } = {}) {
    this.horizonMs = horizonMs;
    this.maxPerKey = maxPerKey;
    this.maxKeys = maxKeys;
    this.byKey = new Map();
  }

  /** Add the box (or null) of `key` captured at `captureMs`; entries stay sorted by capture time. */
  add(key, captureMs, item) {
    let list = this.byKey.get(key);
    if (!list) {
      if (this.byKey.size >= this.maxKeys) this.byKey.delete(this.byKey.keys().next().value);
      list = [];
      this.byKey.set(key, list);
    }
    let i = list.length;
    while (i > 0 && list[i - 1].captureMs > captureMs) i--;
    list.splice(i, 0, { captureMs, item });
    if (list.length > this.maxPerKey) list.splice(0, list.length - this.maxPerKey);
  }

  /** Every key's entry to draw for a frame captured at `frameMs`. */
  at(frameMs, holdMs, leadMs = 0) {
    const out = [];
    for (const [key, list] of this.byKey) {
      for (let i = list.length - 1; i >= 0; i--) {
        const e = list[i];
        if (e.captureMs > frameMs + leadMs) continue;
        if (frameMs - e.captureMs <= holdMs && e.item) out.push({ key, captureMs: e.captureMs, item: e.item });
        break;
      }
    }
    return out;
  }

  /** Forget entries older than the horizon before `nowMs`, and keys left empty. */
  prune(nowMs) {
    const limit = nowMs - this.horizonMs;
    for (const [key, list] of this.byKey) {
      let n = 0;
      while (n < list.length - 1 && list[n].captureMs < limit) n++;
      if (n) list.splice(0, n);
      if (list.length === 1 && list[0].captureMs < limit) this.byKey.delete(key);
    }
  }

  clear() {
    this.byKey.clear();
  }

  get size() {
    let n = 0;
    for (const list of this.byKey.values()) n += list.length;
    return n;
  }
}
