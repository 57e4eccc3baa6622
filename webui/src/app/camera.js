// The camera the officer watches and the commands that act on it: zoom, point, start and stop tracking.

import { nextZoom } from "../ui/topmenu.js";

export class CameraControl {
  /**
   * `state`: the store; `commands`: the Commands sender; `settings`: tracker and label of new tracks;
   * `player` and `menu`: the video player and top menu it drives; `onPointMode(on)`: point mode changed.
   */
  constructor(state, commands, settings, { player, menu, onPointMode, onCamera }) {
    this.state = state;
    this.commands = commands;
    this.settings = settings;
    this.player = player;
    this.menu = menu;
    this.onPointMode = onPointMode;
    this.onCamera = onCamera || (() => {});
    this.current = null;
    this.chosen = false;
    this.pointing = false;
  }

  /** The camera shown ({asset, camera}), or null. */
  get selected() {
    return this.current;
  }

  /** Whether the next click on the video or the map points the camera. */
  get pointMode() {
    return this.pointing;
  }

  /**
   * Show camera `key` ("asset/camera"); "" or an unknown camera shows none. A choice of the officer's
   * (`chosen`, the default) ends the automatic pick of the first camera with video.
   */
  watch(key, chosen = true) {
    if (chosen) this.chosen = true;
    const [asset, camera] = (key || "").split("/");
    const info = asset ? this.state.camera(asset, camera) : null;
    const before = this.current;
    this.current = info ? { asset, camera } : null;
    this.menu.setCameras(this.state.cameras(), this.current ? key : "");
    this.player.select(this.current ? asset : null, camera, info);
    const a = this.current && this.state.getAsset(asset);
    if (a && a.telemetry && a.telemetry.camera) this.menu.setZoom(a.telemetry.camera.zoom);
    const same = before && this.current && before.asset === asset && before.camera === camera;
    if (!same) this.onCamera(this.current);
  }

  /** Show the camera after the current one (in the store's order), wrapping around. */
  next() {
    const cams = this.state.cameras();
    if (!cams.length) return;
    const cur = this.current;
    const i = cur ? cams.findIndex((c) => c.asset === cur.asset && c.camera === cur.camera) : -1;
    const c = cams[(i + 1) % cams.length];
    this.watch(`${c.asset}/${c.camera}`);
  }

  /**
   * An asset's status or telemetry changed: the camera list, and the shown camera's stream. Until the officer
   * chooses, the first camera of the menu with live video is shown (a fresh workstation shows video without a
   * click), also when a camera ahead of the one shown gets its video later.
   */
  assetChanged(a) {
    if (!this.chosen) {
      const first = this.state.cameras().find((c) => c.info.whep_url);
      const key = first ? `${first.asset}/${first.camera}` : null;
      const cur = this.current;
      if (key && (!cur || `${cur.asset}/${cur.camera}` !== key)) {
        this.watch(key, false);
        return;
      }
    }
    const cur = this.current;
    this.menu.setCameras(this.state.cameras(), cur ? `${cur.asset}/${cur.camera}` : "");
    if (cur && cur.asset === a.name) {
      const info = this.state.camera(cur.asset, cur.camera);
      if (info) this.player.updateInfo(info);
    }
  }

  zoom(z) {
    const cur = this.current;
    if (cur) this.commands.send("zoom", { asset: cur.asset, camera: cur.camera, zoom: z }, "Zoom");
  }

  /** One step of the menu's zoom levels in (`dir` 1) or out (-1). */
  stepZoom(dir) {
    if (!this.current) return;
    const z = nextZoom(this.menu.zoomLevel, dir);
    this.menu.setZoom(z);
    this.zoom(z);
  }

  setPointMode(on) {
    this.pointing = this.player.setPointMode(on);
    this.menu.setPointMode(this.pointing);
    this.onPointMode(this.pointing);
  }

  togglePointMode() {
    this.setPointMode(!this.pointing);
  }

  /** A map click: in point mode, point the shown camera at `location` ({lat, lon}); whether it was used. */
  pointAt(location) {
    const cur = this.current;
    if (!this.pointing || !cur) return false;
    this.setPointMode(false);
    this.commands.send("point", { asset: cur.asset, camera: cur.camera, location }, "Point");
    return true;
  }

  /** A click on the video in point mode: point camera `cam` at image `pixel` ({u, v, frame_seq}). */
  pointAtPixel(cam, pixel) {
    this.setPointMode(false);
    return this.commands.send("point", { asset: cam.asset, camera: cam.camera, pixel }, "Point");
  }

  /** A box drawn on the video of `cam` over frame `frameSeq`: start a track with the chosen tracker. */
  startTrack(cam, box, frameSeq) {
    const body = {
      asset: cam.asset,
      camera: cam.camera,
      box,
      frame_seq: frameSeq,
      tracker: this.settings.get("tracker"),
      label: this.settings.get("trackLabel"),
    };
    return this.commands.send("track/start", body, "Track start");
  }

  /** Stop the newest live track of the shown camera. */
  stopTrack() {
    const cur = this.current;
    const t = cur && this.state.newestLiveTrack(cur.asset, cur.camera);
    if (t) this.commands.send("track/stop", { asset: t.asset, camera: t.camera, track_id: t.id }, "Track stop");
  }
}
