// What the video overlay draws for a Detections or TrackUpdate message of the live stream.

import { ms } from "../core/format.js";

/** Overlay key, capture time and item of a Detections message: one box per detection. */
export function detectionItem(d) {
  const f = d.frame;
  const boxes = d.detections.map((x) => ({
    box: x.box,
    label: x.label,
    text: `${x.label} ${Math.round(x.score * 100)}%${x.track_id ? ` #${x.track_id}` : ""}`,
  }));
  return { key: `det:${d.detector}`, captureMs: ms(f.capture_time), item: { kind: "detection", seq: f.seq, boxes } };
}

/** Overlay key, capture time and item of a TrackUpdate: its box, or null (lost, stopped) to hide it. */
export function trackItem(u) {
  const f = u.frame;
  const item = u.box
    ? { kind: "track", seq: f.seq, boxes: [{ box: u.box, label: u.label, text: `track ${u.track_id} ${u.state}` }] }
    : null;
  return { key: `track:${u.track_id}`, captureMs: ms(f.capture_time), item };
}

/** Overlay entry of a stored fix (GET /events, a LocalizedObject) for replay: its object's box at its frame. */
export function fixItem(f) {
  const text = `${f.label} ${Math.round(f.score * 100)}% #${f.object_id}`;
  return {
    key: `fix:${f.object_id}`,
    captureMs: ms(f.capture_time),
    item: { kind: f.source === "track" ? "track" : "detection", seq: f.frame_seq, boxes: [{ box: f.box, label: f.label, text }] },
  };
}
