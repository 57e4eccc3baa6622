// Recorded clips for replay: fetched with the session's bearer token (a <video> element cannot send it) and
// played from a blob URL; the clip's first frame's capture time comes from its X-Clip-Start header.

import { ClipClock } from "../core/replaytime.js";

/** Path of a camera's recordings route (`what`: "" for the segment list, "clip" or "objects"). */
export function recordingsPath(asset, camera, what = "") {
  const base = `/recordings/${encodeURIComponent(asset)}/${encodeURIComponent(camera)}`;
  return what ? `${base}/${what}` : base;
}

const iso = (t) => new Date(t).toISOString();

export class ClipLoader {
  /** `api`: the REST client (its `request` sends the token). */
  constructor(api) {
    this.api = api;
  }

  /**
   * The MP4 clip of `asset`/`camera` for [startMs, endMs): {url (a blob URL: `release` it), clock, startMs,
   * endMs (what was asked), bytes}. Throws the API's error (404: nothing recorded in the range).
   */
  async fetch(asset, camera, startMs, endMs, signal) {
    const res = await this.api.request("GET", recordingsPath(asset, camera, "clip"), {
      params: { start: iso(startMs), end: iso(endMs), format: "mp4" },
      signal,
      raw: true,
    });
    const first = Date.parse(res.headers.get("X-Clip-Start"));
    if (!Number.isFinite(first)) throw new Error("the clip has no X-Clip-Start time");
    const blob = await res.blob();
    return { url: URL.createObjectURL(blob), clock: new ClipClock(first), startMs, endMs, bytes: blob.size };
  }

  /** Free a clip's blob. */
  release(clip) {
    if (clip && clip.url) URL.revokeObjectURL(clip.url);
  }
}
