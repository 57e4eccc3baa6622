// The workstation's composition root: builds the stores, components and controllers and connects them.
// Each piece does one job behind its own methods (app/ holds the controllers); nothing here keeps state.

import "./styles.css";
import { Api } from "./core/api.js";
import { LiveStream } from "./core/sse.js";
import { State } from "./core/state.js";
import { Settings } from "./core/settings.js";
import { el } from "./core/dom.js";
import { MapView } from "./map/view.js";
import { AssetLayer } from "./map/assets.js";
import { ObjectLayer } from "./map/objects.js";
import { ObstacleLayer } from "./map/obstacles.js";
import { ZoneLayer } from "./map/zones.js";
import { MapWorkspace } from "./map/workspace.js";
import { Player } from "./video/player.js";
import { ClipLoader } from "./video/clips.js";
import { ReplayLayer } from "./map/replay.js";
import { ReplayBar } from "./ui/replaybar.js";
import { ReplayControl } from "./app/replay.js";
import { StatusBar } from "./ui/statusbar.js";
import { EventList } from "./ui/eventlist.js";
import { AssetList } from "./ui/assetlist.js";
import { AlertPanel } from "./ui/alerts.js";
import { Snapshots } from "./ui/snapshots.js";
import { TopMenu } from "./ui/topmenu.js";
import { Toast } from "./ui/toast.js";
import { helpDialog, settingsDialog } from "./ui/dialogs.js";
import { bindKeys } from "./ui/keys.js";
import { Commands } from "./app/commands.js";
import { CameraControl } from "./app/camera.js";
import { MapFocus } from "./app/focus.js";
import { StatusReport } from "./app/status.js";
import { detectionItem, trackItem } from "./app/boxes.js";
import { catchUp, routeEntries } from "./app/live.js";
import { SessionFlow } from "./app/session.js";

/** How often ages, stale assets and fading obstacles are repainted without new data (ms). */
const REPAINT_MS = 1000;
/** How often the services' lag and stale drops are read (ms). */
const LAG_POLL_MS = 5000;

async function main() {
  const $ = (id) => document.getElementById(id);
  const settings = new Settings();
  await settings.load();
  const api = new Api();
  const state = new State();
  const toast = new Toast($("toast"));
  const report = new StatusReport(new StatusBar($("status-bar"), (key) => {
    if (key.startsWith("asset:")) showAsset(key.slice("asset:".length));
    else if (key.startsWith("rec:")) showAsset(key.slice("rec:".length));
  }));
  const commands = new Commands(api, {
    onStatus: (level, text, detail) => report.command(level, text, detail),
    onMessage: (text) => toast.show(text),
  });

  // --- map and lists ----------------------------------------------------------------------------
  const view = new MapView($("map"), settings);
  const focus = new MapFocus(view, state, {
    onObject: (id) => {
      events.select(id, false);
      workspace.inspector.object(id);
    },
    reveal: (id, at) => objects.reveal(id, at),
  });
  /** Centre on an asset and show its popup (position, range rings). */
  const showAsset = (name) => {
    focus.asset(name);
    workspace.inspector.asset(name);
  };
  const workspace = new MapWorkspace(view, {
    api, state, settings, onMessage: (text) => toast.show(text), onAsset: showAsset,
  });
  const footprints = new AssetLayer(view, state, settings, showAsset);
  const objects = new ObjectLayer(view, state, (id) => focus.object(id));
  const obstacles = new ObstacleLayer(view, state);
  const zones = new ZoneLayer(view, api, state, (text) => toast.show(text));
  const events = new EventList($("events"), state, new Snapshots(api), (id, at) => focus.object(id, at),
    (id) => replay.replayObject(id));
  new AssetList($("assets"), state, {
    onFocus: showAsset,
    onWatch: (asset, camera) => cameraControl.watch(`${asset}/${camera}`),
  });
  const alerts = new AlertPanel($("alerts"), api, state, {
    onFocus: (a) => focus.alert(a),
    onChange: (open) => report.alerts(open),
  });

  // --- video and camera commands ----------------------------------------------------------------
  const player = new Player($("video"), settings, {
    onBox: (cam, box, frameSeq) => cameraControl.startTrack(cam, box, frameSeq),
    onPoint: (cam, pixel) => cameraControl.pointAtPixel(cam, pixel),
    onState: (cam, s) => report.video(cam.key, s),
    token: () => api.token,
    onReplayFrame: (t) => replay.frame(t),
    onClipEnd: () => replay.clipEnded(),
  });
  const replayBar = new ReplayBar($("video"), {
    onSeek: (t) => replay.seek(t),
    onLive: () => replay.live(),
    onPlay: (play) => replay.setPlaying(play),
    onWindow: () => replay.refresh(),
  });
  let replayShownAt = 0;
  const replay = new ReplayControl({
    api,
    state,
    clips: new ClipLoader(api),
    player,
    bar: replayBar,
    layer: new ReplayLayer(view),
    camera: () => cameraControl.selected,
    watch: (key) => cameraControl.watch(key),
    onReplay: (key, t) => {
      // the status bar says which moment is replayed, a few times a second (the caption says it every frame)
      if (t !== null && performance.now() - replayShownAt < 250) return;
      replayShownAt = performance.now();
      report.replay(key, t);
    },
    onError: (text) => toast.show(text),
  });
  const menu = new TopMenu($("top-menu"), settings, {
    camera: (key) => cameraControl.watch(key),
    zoom: (z) => cameraControl.zoom(z),
    pointMode: () => cameraControl.togglePointMode(),
    stopTrack: () => cameraControl.stopTrack(),
    newZone: () => zones.start(),
    settings: () => settingsUi.open(),
    help: () => help.toggle(),
    logout: () => api.logout(),
  });
  const cameraControl = new CameraControl(state, commands, settings, {
    player,
    menu,
    onCamera: () => replay.cameraChanged(),
    onPointMode: (on) => {
      $("map").classList.toggle("point-mode", on);
      if (on) workspace.inspector.close(); // a popup over the map would take the click meant for the camera
    },
  });
  const settingsUi = settingsDialog(settings);
  const help = helpDialog();

  view.onClick((location) => workspace.click(location) || zones.click(location) || cameraControl.pointAt(location));
  view.onDoubleClick(() => zones.finish());
  bindKeys({
    help: () => help.toggle(),
    filter: () => events.focusFilter(),
    next: () => events.move(1),
    previous: () => events.move(-1),
    focus: () => events.focusSelected(),
    camera: () => cameraControl.next(),
    zoomIn: () => cameraControl.stepZoom(1),
    zoomOut: () => cameraControl.stepZoom(-1),
    point: () => cameraControl.togglePointMode(),
    stopTrack: () => cameraControl.stopTrack(),
    asset: () => cameraControl.selected && showAsset(cameraControl.selected.asset),
    acknowledge: () => alerts.acknowledgeOldest(),
    zone: () => zones.start(),
    measure: () => workspace.measure.start(),
    search: () => workspace.search.focus(),
    enter: () => (zones.isDrawing ? zones.finish() : events.focusSelected()),
    escape: () => {
      workspace.escape();
      zones.cancel();
      cameraControl.setPointMode(false);
      player.cancelDrag();
    },
  });

  // --- store changes and the clock --------------------------------------------------------------
  state.on("asset", (a) => {
    report.asset(a);
    cameraControl.assetChanged(a);
  });
  state.on("track-removed", (t) => report.trackGone(t));
  setInterval(() => {
    for (const a of state.allAssets()) report.asset(a);
    footprints.tick();
    obstacles.tick();
  }, REPAINT_MS);

  // --- live stream ------------------------------------------------------------------------------
  const stream = new LiveStream(api.url("/stream"), () => api.headers());
  const overlay = ({ frame }, { key, captureMs, item }) => player.addBox(frame.asset, frame.camera, key, captureMs, item);
  routeEntries(stream, {
    localized: (d) => state.applyLocalized(d),
    objects: (d) => state.applyObjectEvent(d),
    assets: (d) => state.applyAsset(d, true),
    telemetry: (d) => state.applyTelemetry(d),
    obstacles: (d) => state.applyObstacle(d),
    alerts: (d) => state.applyAlert(d),
    zones: (d) => (d.deleted ? state.removeZone(d.id) : state.applyZone(d)),
    detections: (d) => {
      footprints.framePose(d.frame);
      overlay(d, detectionItem(d));
    },
    tracks: (d) => {
      report.track(state.applyTrack(d));
      overlay(d, trackItem(d));
    },
    commands: (d) => commands.acknowledged(d),
  });
  stream.on("state", (s, delayMs) => report.stream(s, delayMs));
  stream.on("unauthorized", () => api.logout(false));

  // --- session ----------------------------------------------------------------------------------
  let lagTimer;
  const session = new SessionFlow(api, {
    onBegin: async () => {
      const may = api.mayCommand;
      document.body.classList.toggle("role-viewer", !may);
      menu.setUser(api.user, may);
      player.setCommand(may);
      alerts.setCommand(may);
      report.user(api.user);
      await api.discover();
      stream.start();
      await Promise.all([workspace.load(), catchUp(api, state, { onTrack: (t) => report.track(t) })]);
      menu.showZones(await zones.enable());
      events.showReplay(replay.enable());
      await alerts.enable();
      alerts.refreshCount();
      const lag = () => api.get("/services/status").then((s) => report.lag(s), () => {});
      lag();
      lagTimer = setInterval(lag, LAG_POLL_MS);
      document.body.classList.add("ready");
    },
    onEnd: () => {
      clearInterval(lagTimer);
      replay.disable();
      stream.stop();
      player.select(null);
      document.body.classList.remove("ready");
    },
  });
  await session.resume();
}

main().catch((err) => {
  document.body.append(el("p", { class: "fatal", text: `The workstation failed to start: ${err.message}` }));
  console.error(err);
});
