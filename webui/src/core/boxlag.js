// How late the analysis boxes arrive, and the video delay that lets them meet their frames.

/**
 * Ages of recently arrived boxes (arrival time less capture time, ms). `delayFor(minMs)` is the receive
 * delay to give the video so that most boxes (`quantile`) are in before their frame shows: at least the
 * officer's setting, at most `maxMs` (a video further behind is no use for pointing a camera).
 */
export class BoxLag {
  constructor({ size = 60, quantile = 0.9, marginMs = 150, maxMs = 3000, minSamples = 1 } = {}) {
    this.size = size;
    this.quantile = quantile;
    this.marginMs = marginMs;
    this.maxMs = maxMs;
    this.minSamples = minSamples;
    this.ages = [];
  }

  /** A box captured at `captureMs` arrived at `nowMs` (both on the workstation's clock). */
  add(captureMs, nowMs) {
    const age = nowMs - captureMs;
    if (!Number.isFinite(age) || age < 0) return;
    this.ages.push(age);
    if (this.ages.length > this.size) this.ages.shift();
  }

  /** The video delay (ms) for the boxes seen lately, never under `minMs`. */
  delayFor(minMs) {
    if (this.ages.length < this.minSamples) return minMs;
    const sorted = [...this.ages].sort((a, b) => a - b);
    const late = sorted[Math.min(sorted.length - 1, Math.floor(this.quantile * sorted.length))];
    return Math.round(Math.max(minMs, Math.min(this.maxMs, late + this.marginMs)));
  }

  clear() {
    this.ages = [];
  }
}
