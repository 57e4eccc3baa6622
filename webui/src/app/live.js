// The live stream's entries routed to their handlers, and the REST catch-up after logging in.

/**
 * Route each entry of `stream` (a LiveStream) to `handlers[event](payload)`. An event without a handler
 * is ignored; an entry that is not JSON is logged and skipped.
 */
export function routeEntries(stream, handlers) {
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
}

const NONE = { items: [] };

/**
 * Fill `state` from the REST API (assets, newest fixes and object events, live tracks, obstacles), oldest first so the
 * newest ends up on top; `onTrack(track)` for each live track. A route that fails leaves its list empty.
 */
export async function catchUp(api, state, { onTrack }) {
  const [assets, events, objects, tracks, obstacles] = await Promise.all([
    api.get("/assets").catch(() => NONE),
    api.get("/events", { limit: 200 }).catch(() => NONE),
    api.get("/objects", { limit: 200 }).catch(() => NONE),
    api.get("/tracks", { limit: 100 }).catch(() => NONE),
    api.get("/obstacles", { limit: 500 }).catch(() => NONE),
  ]);
  for (const a of assets.items) state.applyAsset(a);
  for (const e of events.items.slice().reverse()) state.applyLocalized(e);
  for (const ev of objects.items.slice().reverse()) state.applyObjectEvent(ev);
  for (const t of tracks.items.slice().reverse()) if (t.state && t.state !== "stopped") onTrack(state.applyTrack(t));
  for (const o of obstacles.items.slice().reverse()) state.applyObstacle(o);
}
