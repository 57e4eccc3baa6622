// The workstation's controllers (app/) against small stand-ins for the components they drive.
import { test } from "node:test";
import assert from "node:assert/strict";
import { Commands, outcomeLevel } from "../src/app/commands.js";
import { detectionItem, trackItem } from "../src/app/boxes.js";
import { assetLine, lagLine, recordingLine, streamLine, StatusReport } from "../src/app/status.js";
import { CameraControl } from "../src/app/camera.js";
import { nextZoom, nearestZoom } from "../src/ui/topmenu.js";
import { State } from "../src/core/state.js";

const frame = { asset: "uav1", camera: "eo", seq: 7, capture_time: "2026-01-02T03:04:05.678Z" };

test("detections become one overlay item per detector with labelled boxes", () => {
  const box = { x1: 1, y1: 2, x2: 3, y2: 4 };
  const d = { frame, detector: "yolo", detections: [{ box, label: "person", score: 0.876, track_id: "t-3" }] };
  assert.deepEqual(detectionItem(d), {
    key: "det:yolo",
    captureMs: Date.parse(frame.capture_time),
    item: { kind: "detection", seq: 7, boxes: [{ box, label: "person", text: "person 88% #t-3" }] },
  });
});

test("a track update without a box hides its key", () => {
  const u = { frame, track_id: "t-1", state: "lost", label: "vehicle", box: null };
  assert.deepEqual(trackItem(u), { key: "track:t-1", captureMs: Date.parse(frame.capture_time), item: null });
  const shown = trackItem({ ...u, state: "tracking", box: { x1: 0, y1: 0, x2: 1, y2: 1 } });
  assert.equal(shown.item.boxes[0].text, "track t-1 tracking");
});

function fakeApi({ mayCommand = true, fail = null } = {}) {
  const posted = [];
  return {
    mayCommand,
    posted,
    async post(path, body) {
      if (fail) throw new Error(fail);
      posted.push([path, body]);
      return { id: `c-${posted.length}`, status: "pending" };
    },
  };
}

test("commands report their own outcomes, named as sent, and ignore other workstations' acks", async () => {
  const lines = [];
  const messages = [];
  const api = fakeApi();
  const commands = new Commands(api, { onStatus: (...l) => lines.push(l), onMessage: (t) => messages.push(t) });
  const rec = await commands.send("zoom", { zoom: 2 }, "Zoom");
  assert.equal(rec.id, "c-1");
  assert.deepEqual(api.posted, [["/commands/zoom", { zoom: 2 }]]);
  assert.deepEqual(lines.at(-1), ["info", "Zoom: pending", "c-1"]);
  commands.acknowledged({ command_id: "someone-else", status: "failed", event: "x" });
  assert.equal(lines.length, 1);
  commands.acknowledged({ command_id: "c-1", status: "failed", event: "zoom", reason: "no gimbal" });
  assert.deepEqual(lines.at(-1), ["alert", "Zoom: failed", "no gimbal"]);
  assert.deepEqual(messages, ["Zoom failed: no gimbal"]);
});

test("an acknowledgement that comes before the POST returned is reported once the POST returns", async () => {
  const lines = [];
  const api = fakeApi();
  const commands = new Commands(api, { onStatus: (...l) => lines.push(l), onMessage: () => {} });
  commands.acknowledged({ command_id: "c-1", status: "pending", event: "issued" });
  commands.acknowledged({ command_id: "c-1", status: "done", event: "ack" });
  commands.acknowledged({ command_id: "someone-else", status: "done", event: "ack" });
  assert.equal(lines.length, 0);
  await commands.send("point", { location: {} }, "Point");
  assert.deepEqual(lines, [["info", "Point: pending", "c-1"], ["ok", "Point: done", "c-1"]]);
});

test("a viewer's command is refused before it is sent; a refused POST is reported", async () => {
  const messages = [];
  const viewer = fakeApi({ mayCommand: false });
  const none = new Commands(viewer, { onStatus: () => {}, onMessage: (t) => messages.push(t) });
  assert.equal(await none.send("zoom", {}, "Zoom"), null);
  assert.deepEqual(viewer.posted, []);
  const lines = [];
  const refused = new Commands(fakeApi({ fail: "forbidden" }), { onStatus: (...l) => lines.push(l), onMessage: (t) => messages.push(t) });
  assert.equal(await refused.send("point", {}, "Point"), null);
  assert.deepEqual(lines, [["alert", "Point: refused", "forbidden"]]);
  assert.deepEqual(messages, ["Your role cannot send commands", "Point refused: forbidden"]);
  assert.equal(outcomeLevel("done"), "ok");
  assert.equal(outcomeLevel("sent"), "info");
});

test("status lines: an asset's recording box is green while recording, amber paused, red on a low disk", () => {
  const cameras = [
    { camera: "rgb", recording: "recording" },
    { camera: "ir", recording: "disk_low", recording_detail: "1.0% of the disk free" },
    { camera: "zoom" },
  ];
  const a = { name: "uav1", status: { state: "online", cameras } };
  assert.deepEqual(recordingLine(a), {
    level: "alert",
    text: "Rec uav1/ir: disk low",
    title: "rgb: recording\nir: disk low (1.0% of the disk free)",
  });
  const one = { name: "mast1", status: { state: "online", cameras: [{ camera: "thermal", recording: "paused" }] } };
  assert.deepEqual(recordingLine(one), { level: "warn", text: "Rec mast1: paused", title: "thermal: paused" });
  assert.equal(recordingLine({ name: "cam", status: { state: "online", cameras: [{ camera: "c" }] } }), null);
  const bar = { lines: new Map(), set(k, level, text) { this.lines.set(k, [level, text]); }, remove(k) { this.lines.delete(k); } };
  const report = new StatusReport(bar);
  report.asset(one);
  assert.deepEqual(bar.lines.get("rec:mast1"), ["warn", "Rec mast1: paused"]);
  report.asset({ ...one, status: { state: "online", cameras: [{ camera: "thermal" }] } });
  assert.equal(bar.lines.has("rec:mast1"), false);
});

test("status lines: a stalled stream makes an online asset red; the stream's retry delay is shown", () => {
  const now = Date.now();
  const a = { name: "cam1", status: { state: "online", cameras: [{ stream: "stalled" }] }, lastTelemetryMs: now };
  assert.deepEqual(assetLine(a, now), { level: "alert", text: "cam1: video stalled" });
  assert.deepEqual(assetLine({ ...a, status: { state: "online", cameras: [] } }, now), { level: "ok", text: "cam1: online" });
  assert.deepEqual(streamLine("retrying", 4200), { level: "alert", text: "Back end: retry in 4 s" });
  const bar = { lines: new Map(), set(k, level, text) { this.lines.set(k, [level, text]); }, remove(k) { this.lines.delete(k); } };
  const report = new StatusReport(bar);
  report.track({ id: "t-1", state: "lost", asset: "uav1", camera: "eo" });
  assert.deepEqual(bar.lines.get("track:t-1"), ["alert", "Track t-1: lost"]);
  report.trackGone({ id: "t-1" });
  assert.equal(bar.lines.has("track:t-1"), false);
});

test("the lag box turns amber while the services drop stale work, and says how much", () => {
  const item = { service: "localization", instance: "0", dropped_stale: 4, budget_s: 5 };
  const busy = { items: [item], dropped_stale: 4, lag_s: 3.24 };
  assert.deepEqual(lagLine(busy, 0), {
    level: "warn",
    text: "Lag 3.2 s, 4 stale dropped",
    title: "localization/0: 4 dropped, budget 5 s",
  });
  assert.equal(lagLine(busy, 4).level, "ok", "no new drops since the last poll");
  assert.deepEqual(lagLine({ items: [], dropped_stale: 0, lag_s: null }, undefined), { level: "ok", text: "Lag –", title: "" });
  const lines = new Map();
  const report = new StatusReport({ set: (key, level, text) => lines.set(key, [level, text]) });
  report.lag(busy);
  assert.deepEqual(lines.get("lag"), ["warn", "Lag 3.2 s, 4 stale dropped"]);
  report.lag({ ...busy, lag_s: 0.5 });
  assert.deepEqual(lines.get("lag"), ["ok", "Lag 0.5 s, 4 stale dropped"]);
});

test("zoom steps from the nearest menu level and stops at the ends", () => {
  assert.equal(nearestZoom(2.2), 2);
  assert.equal(nextZoom(2.2, 1), 3);
  assert.equal(nextZoom(1, -1), 1);
  assert.equal(nextZoom(30, 1), 30);
});

function camera(state) {
  const sent = [];
  const commands = { send: (kind, body) => sent.push([kind, body]) };
  const player = { selected: null, pointMode: false, select(asset, cam) { this.selected = asset ? `${asset}/${cam}` : null; },
    setPointMode(on) { this.pointMode = on; return on; }, updateInfo() {} };
  const menu = { zoomLevel: 1, cameras: [], setCameras(c) { this.cameras = c; }, setZoom(z) { this.zoomLevel = z; }, setPointMode() {} };
  const settings = { get: (k) => ({ tracker: "KCF", trackLabel: "person" })[k] };
  let pointing = null;
  const control = new CameraControl(state, commands, settings, { player, menu, onPointMode: (on) => (pointing = on) });
  return { control, sent, player, menu, pointing: () => pointing };
}

test("camera control: watch, next, zoom steps, point mode and stopping the newest live track", () => {
  const state = new State();
  for (const name of ["uav1", "uav2"]) {
    state.applyAsset({ asset: name, kind: "uav", state: "online", cameras: [{ camera: "eo", modality: "rgb" }], status_time: "2026-01-01T00:00:00Z" }, true);
  }
  const { control, sent, player, menu, pointing } = camera(state);
  control.watch("uav1/eo");
  assert.deepEqual(control.selected, { asset: "uav1", camera: "eo" });
  assert.equal(player.selected, "uav1/eo");
  control.next();
  assert.equal(player.selected, "uav2/eo");
  control.stepZoom(1);
  assert.equal(menu.zoomLevel, 1.5);
  assert.deepEqual(sent.at(-1), ["zoom", { asset: "uav2", camera: "eo", zoom: 1.5 }]);
  assert.equal(control.pointAt({ lat: 1, lon: 2 }), false);
  control.togglePointMode();
  assert.equal(pointing(), true);
  assert.equal(control.pointAt({ lat: 1, lon: 2 }), true);
  assert.deepEqual(sent.at(-1), ["point", { asset: "uav2", camera: "eo", location: { lat: 1, lon: 2 } }]);
  assert.equal(control.pointMode, false);
  for (const [id, st] of [["t-1", "tracking"], ["t-2", "tracking"], ["t-3", "stopped"]]) {
    state.applyTrack({ track_id: id, state: st, frame: { asset: "uav2", camera: "eo", capture_time: "2026-01-01T00:00:01Z" } });
  }
  control.stopTrack();
  assert.deepEqual(sent.at(-1), ["track/stop", { asset: "uav2", camera: "eo", track_id: "t-2" }]);
  control.startTrack({ asset: "uav2", camera: "eo" }, { x1: 0, y1: 0, x2: 5, y2: 5 }, 12);
  assert.equal(sent.at(-1)[1].tracker, "KCF");
  control.watch("nope/none");
  assert.equal(control.selected, null);
  assert.equal(player.selected, null);
});

test("camera control: until the officer chooses, the first camera with video is shown", () => {
  const state = new State();
  const { control, player } = camera(state);
  const status = (name, cameras) => ({ asset: name, kind: "uav", state: "online", cameras, status_time: "2026-01-01T00:00:00Z" });
  state.on("asset", (a) => control.assetChanged(a));
  state.applyAsset(status("usv1", [{ camera: "ir", modality: "thermal" }]), true);
  assert.equal(player.selected, null); // a camera without a live video endpoint is not picked
  state.applyAsset(status("uav1", [{ camera: "eo", modality: "rgb", whep_url: "http://ingest:8889/whep/uav1/eo" }]), true);
  assert.equal(player.selected, "uav1/eo");
  control.watch("");
  state.applyAsset(status("uav1", [{ camera: "eo", modality: "rgb", whep_url: "http://ingest:8889/whep/uav1/eo" }]), true);
  assert.equal(player.selected, null); // "no camera", chosen by the officer, stays
});

test("camera control: a camera ahead in the menu that gets its video later is shown, until the officer chooses", () => {
  const state = new State();
  const { control, player } = camera(state);
  const status = (name, cameras) => ({ asset: name, kind: "uav", state: "online", cameras, status_time: "2026-01-01T00:00:00Z" });
  const live = (name, cam) => ({ camera: cam, modality: "rgb", whep_url: `http://ingest:8889/whep/${name}/${cam}` });
  state.on("asset", (a) => control.assetChanged(a));
  state.applyAsset(status("uav1", [{ camera: "eo", modality: "rgb" }]), true);
  state.applyAsset(status("mast1", [live("mast1", "ir")]), true);
  assert.equal(player.selected, "mast1/ir");
  state.applyAsset(status("uav1", [live("uav1", "eo")]), true);
  assert.equal(player.selected, "uav1/eo"); // the menu's first camera now has video
  control.watch("mast1/ir");
  state.applyAsset(status("uav1", [live("uav1", "eo")]), true);
  assert.equal(player.selected, "mast1/ir"); // the officer's choice stays
});
