// The workstation: wires the stores, the live stream, the map, the video and the lists together.

import "./styles.css";
import { Api } from "./core/api.js";
import { LiveStream } from "./core/sse.js";
import { State } from "./core/state.js";
import { Settings } from "./core/settings.js";
import { ms } from "./core/format.js";
import { el } from "./core/dom.js";
import { MapView } from "./map/view.js";
import { AssetLayer } from "./map/assets.js";
import { ObjectLayer } from "./map/objects.js";
import { ObstacleLayer } from "./map/obstacles.js";
import { ZoneLayer } from "./map/zones.js";
import { MapWorkspace } from "./map/workspace.js";
import { Player } from "./video/player.js";
import { StatusBar } from "./ui/statusbar.js";
import { EventList } from "./ui/eventlist.js";
import { AssetList, assetHealth } from "./ui/assetlist.js";
import { AlertPanel } from "./ui/alerts.js";
import { Snapshots } from "./ui/snapshots.js";
import { TopMenu, ZOOMS } from "./ui/topmenu.js";
import { helpDialog, loginDialog, settingsDialog } from "./ui/dialogs.js";
import { bindKeys } from "./ui/keys.js";

const FOOTPRINT_MIN_MS = 500;
const TRACK_GONE_MS = 30000;

async function main() {
  const settings = new Settings();
  await settings.load();
  const api = new Api();
  const state = new State();
  const $ = (id) => document.getElementById(id);

  const toast = $("toast");
  let toastTimer = null;
  const message = (text) => {
    toast.textContent = text;
    toast.hidden = false;
    clearTimeout(toastTimer);
    toastTimer = setTimeout(() => (toast.hidden = true), 5000);
  };

  const status = new StatusBar($("status-bar"), (key) => {
    if (key.startsWith("asset:")) focusAsset(key.slice(6));
  });
  const view = new MapView($("map"), settings);
  const snapshots = new Snapshots(api);
  let selected = null;

  const focusAsset = (name) => {
    const a = state.assets.get(name);
    if (!a || !a.telemetry) return;
    view.focus(a.telemetry.position.lat, a.telemetry.position.lon, 16);
    workspace.inspector.asset(name);
  };
  const focusObject = (id) => {
    const o = state.objects.get(id);
    if (!o) return;
    view.focus(o.fix.position.lat, o.fix.position.lon);
    events.select(id, false);
    workspace.inspector.object(id);
  };
  const workspace = new MapWorkspace(view, { api, state, settings, onMessage: message, onAsset: focusAsset });

  const assetsLayer = new AssetLayer(view, state, settings, focusAsset);
  new ObjectLayer(view, state, focusObject);
  const obstacles = new ObstacleLayer(view, state);
  const zones = new ZoneLayer(view, api, state, message);
  const events = new EventList($("events"), state, snapshots, focusObject);
  new AssetList($("assets"), state, { onFocus: focusAsset, onWatch: (a, c) => watch(`${a}/${c}`) });
  const alerts = new AlertPanel($("alerts"), api, state, {
    onFocus: (a) => {
      const p = a && (a.position || (a.location && a.location));
      if (p && typeof p.lat === "number") view.focus(p.lat, p.lon);
    },
    onChange: (n) => {
      if (alerts.enabled) status.set("alerts", n ? "alert" : "ok", n ? `${n} alert${n > 1 ? "s" : ""}` : "No alerts");
    },
  });

  // --- commands ---------------------------------------------------------------------------------
  const mine = new Set();
  const command = async (path, body, what) => {
    if (!api.mayCommand) {
      message("Your role cannot send commands");
      return null;
    }
    try {
      const rec = await api.post(`/commands/${path}`, body);
      mine.add(rec.id);
      if (mine.size > 200) mine.delete(mine.values().next().value);
      status.set("command", "info", `${what}: ${rec.status}`, rec.id);
      return rec;
    } catch (err) {
      status.set("command", "alert", `${what}: refused`, err.message);
      message(`${what} refused: ${err.message}`);
      return null;
    }
  };

  const player = new Player($("video"), settings, {
    onBox: (cur, box, frameSeq) =>
      command("track/start", {
        asset: cur.asset, camera: cur.camera, box, frame_seq: frameSeq, tracker: settings.get("tracker"),
        label: settings.get("trackLabel"),
      }, "Track start"),
    onPoint: (cur, pixel) => {
      setPointMode(false);
      return command("point", { asset: cur.asset, camera: cur.camera, pixel }, "Point");
    },
    onState: (cur, s) => status.set("video", s === "playing" ? "ok" : s === "retrying" ? "alert" : "info", `Video ${cur.key}: ${s}`),
  });

  const menu = new TopMenu($("top-menu"), settings, {
    camera: (key) => watch(key),
    zoom: (z) => selected && command("zoom", { asset: selected.asset, camera: selected.camera, zoom: z }, "Zoom"),
    pointMode: () => setPointMode(!player.pointMode),
    stopTrack: () => stopTrack(),
    newZone: () => zones.start(),
    settings: () => settingsUi.open(),
    help: () => help.toggle(),
    logout: () => api.logout(),
  });
  const settingsUi = settingsDialog(settings);
  const help = helpDialog();

  function setPointMode(on) {
    player.setPointMode(on);
    menu.setPointMode(player.pointMode);
    $("map").classList.toggle("point-mode", player.pointMode);
  }

  function watch(key) {
    const [asset, camera] = (key || "").split("/");
    const info = asset ? state.camera(asset, camera) : null;
    selected = info ? { asset, camera } : null;
    menu.setCameras(state.cameras(), selected ? key : "");
    player.select(selected ? asset : null, camera, info);
    const a = selected && state.assets.get(asset);
    if (a && a.telemetry && a.telemetry.camera) menu.setZoom(a.telemetry.camera.zoom);
  }

  function nextCamera() {
    const cams = state.cameras();
    if (!cams.length) return;
    const i = selected ? cams.findIndex((c) => c.asset === selected.asset && c.camera === selected.camera) : -1;
    const c = cams[(i + 1) % cams.length];
    watch(`${c.asset}/${c.camera}`);
  }

  function stepZoom(dir) {
    if (!selected) return;
    const i = ZOOMS.indexOf(Number(menu.zoom.value));
    const z = ZOOMS[Math.min(ZOOMS.length - 1, Math.max(0, i + dir))];
    menu.zoom.value = String(z);
    command("zoom", { asset: selected.asset, camera: selected.camera, zoom: z }, "Zoom");
  }

  function stopTrack() {
    if (!selected) return;
    const live = [...state.tracks.values()].filter(
      (t) => t.asset === selected.asset && t.camera === selected.camera && t.state !== "stopped",
    );
    const t = live[live.length - 1];
    if (t) command("track/stop", { asset: t.asset, camera: t.camera, track_id: t.id }, "Track stop");
  }

  view.map.on("click", (ev) => {
    if (workspace.click(ev.latlng)) return;
    if (zones.click(ev.latlng)) return;
    if (player.pointMode && selected) {
      setPointMode(false);
      command("point", { asset: selected.asset, camera: selected.camera, location: { lat: ev.latlng.lat, lon: ev.latlng.lng } }, "Point");
    }
  });
  view.map.on("dblclick", () => zones.finish());

  bindKeys({
    help: () => help.toggle(),
    filter: () => events.focusFilter(),
    next: () => events.move(1),
    previous: () => events.move(-1),
    focus: () => events.focusSelected(),
    camera: () => nextCamera(),
    zoomIn: () => stepZoom(1),
    zoomOut: () => stepZoom(-1),
    point: () => setPointMode(!player.pointMode),
    stopTrack: () => stopTrack(),
    asset: () => selected && focusAsset(selected.asset),
    acknowledge: () => alerts.acknowledgeOldest(),
    zone: () => zones.start(),
    measure: () => workspace.measure.start(),
    search: () => workspace.search.focus(),
    enter: () => (zones.drawing ? zones.finish() : events.focusSelected()),
    escape: () => {
      workspace.escape();
      zones.cancel();
      setPointMode(false);
      player.drag = null;
    },
  });

  // --- status boxes -----------------------------------------------------------------------------
  const paintAsset = (a) => {
    const h = assetHealth(a);
    const level = h === "online" ? "ok" : h === "offline" ? "alert" : "info";
    const stalled = ((a.status && a.status.cameras) || []).filter((c) => c.stream === "stalled" || c.stream === "failed");
    const alert = level === "alert" || stalled.length > 0;
    const text = stalled.length && h === "online" ? `${a.name}: video ${stalled[0].stream}` : `${a.name}: ${h}`;
    status.set(`asset:${a.name}`, alert ? "alert" : level, text, (a.status && a.status.reason) || "");
  };
  const trackTimers = new Map();
  const paintTrack = (t) => {
    const level = t.state === "lost" ? "alert" : t.state === "stopped" ? "info" : "ok";
    status.set(`track:${t.id}`, level, `Track ${t.id}: ${t.state}`, `${t.asset}/${t.camera} ${t.tracker || ""}`);
    clearTimeout(trackTimers.get(t.id));
    trackTimers.delete(t.id);
    if (t.state === "stopped") {
      trackTimers.set(t.id, setTimeout(() => {
        status.remove(`track:${t.id}`);
        trackTimers.delete(t.id);
      }, TRACK_GONE_MS));
    }
  };
  state.on("track-removed", (t) => status.remove(`track:${t.id}`));
  state.on("asset", (a) => {
    paintAsset(a);
    menu.setCameras(state.cameras(), selected ? `${selected.asset}/${selected.camera}` : "");
    if (selected && selected.asset === a.name) {
      const info = state.camera(selected.asset, selected.camera);
      if (info) player.updateInfo(info);
    }
  });
  setInterval(() => {
    for (const a of state.assets.values()) paintAsset(a);
    assetsLayer.tick();
    obstacles.tick();
  }, 1000);

  // --- live stream ------------------------------------------------------------------------------
  const lastPose = new Map();
  const handlers = {
    localized: (d) => state.applyLocalized(d),
    assets: (d) => state.applyAsset(d, true),
    telemetry: (d) => state.applyTelemetry(d),
    obstacles: (d) => state.applyObstacle(d),
    alerts: (d) => state.applyAlert(d),
    zones: (d) => (d.deleted ? state.removeZone(d.id) : state.applyZone(d)),
    detections: (d) => {
      const f = d.frame;
      const key = `${f.asset}/${f.camera}`;
      const now = performance.now();
      if (f.pose && !(now - (lastPose.get(key) || -Infinity) < FOOTPRINT_MIN_MS)) {
        lastPose.set(key, now);
        assetsLayer.framePose(f);
      }
      const boxes = d.detections.map((x) => ({
        box: x.box, label: x.label, text: `${x.label} ${Math.round(x.score * 100)}%${x.track_id ? ` #${x.track_id}` : ""}`,
      }));
      player.addBox(f.asset, f.camera, `det:${d.detector}`, ms(f.capture_time), { kind: "detection", seq: f.seq, boxes });
    },
    tracks: (d) => {
      const t = state.applyTrack(d);
      paintTrack(t);
      const f = d.frame;
      const item = d.box
        ? { kind: "track", seq: f.seq, boxes: [{ box: d.box, label: d.label, text: `track ${d.track_id} ${d.state}` }] }
        : null;
      player.addBox(f.asset, f.camera, `track:${d.track_id}`, ms(f.capture_time), item);
    },
    commands: (d) => {
      if (!mine.has(d.command_id)) return;
      const bad = ["rejected", "failed", "timeout"].includes(d.status);
      status.set("command", bad ? "alert" : d.status === "done" || d.status === "accepted" ? "ok" : "info",
        `Command ${d.event}: ${d.status}`, d.reason || d.command_id || "");
      if (bad) message(`Command ${d.status}${d.reason ? `: ${d.reason}` : ""}`);
    },
  };
  const stream = new LiveStream(api.url("/stream"), () => api.headers());
  stream.on("message", (m) => {
    const fn = handlers[m.event];
    if (!fn) return;
    let data;
    try {
      data = JSON.parse(m.data);
    } catch {
      console.warn("unreadable stream entry", m.event);
      return;
    }
    fn(data);
  });
  stream.on("state", (s, delay) => {
    const level = s === "open" ? "ok" : s === "closed" ? "info" : "alert";
    const text = s === "open" ? "Back end" : s === "retrying" ? `Back end: retry in ${Math.round(delay / 1000)} s` : `Back end: ${s}`;
    status.set("backend", level, text);
  });
  stream.on("unauthorized", () => api.logout(false));

  async function load() {
    const [assetList, eventPage, trackPage, obstaclePage] = await Promise.all([
      api.get("/assets").catch(() => ({ items: [] })),
      api.get("/events", { limit: 200 }).catch(() => ({ items: [] })),
      api.get("/tracks", { limit: 100 }).catch(() => ({ items: [] })),
      api.get("/obstacles", { limit: 500 }).catch(() => ({ items: [] })),
    ]);
    for (const a of assetList.items) state.applyAsset(a);
    for (const e of eventPage.items.slice().reverse()) state.applyLocalized(e);
    for (const t of trackPage.items.slice().reverse()) if (t.state && t.state !== "stopped") paintTrack(state.applyTrack(t));
    for (const o of obstaclePage.items.slice().reverse()) state.applyObstacle(o);
  }

  // --- session ----------------------------------------------------------------------------------
  const login = loginDialog(api, () => start());
  async function start() {
    const may = api.mayCommand;
    document.body.classList.toggle("role-viewer", !may);
    menu.setUser(api.user, may);
    player.setCommand(may);
    status.set("user", "info", `${api.user.username}: ${api.user.role}`);
    await api.discover();
    stream.start();
    await Promise.all([workspace.load(), load()]);
    if (await zones.enable()) menu.zones.hidden = false;
    await alerts.enable();
    alerts.refreshCount();
    document.body.classList.add("ready");
  }
  api.on("session", (s) => {
    if (s) return;
    stream.stop();
    player.select(null);
    document.body.classList.remove("ready");
    login.showModal();
  });

  window.__inus = { state, map: view.map, player, api, settings, stream };
  if (api.token) {
    try {
      await api.get("/auth/me");
      await start();
      return;
    } catch {
      await api.logout(false);
      return;
    }
  }
  login.showModal();
}

main().catch((err) => {
  document.body.append(el("p", { class: "fatal", text: `The workstation failed to start: ${err.message}` }));
  console.error(err);
});
