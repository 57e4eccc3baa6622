// Centring the map on what the officer picked: an asset, an object (also selected in the event list), an alert.

export class MapFocus {
  /**
   * `view`: the MapView; `state`: the store; `onObject(id)`: an object was focused (select it in lists);
   * `reveal(id, at)`: show that object's own marker where a cluster holds it, the map centred on `at` again.
   */
  constructor(view, state, { onObject, reveal }) {
    this.view = view;
    this.state = state;
    this.onObject = onObject;
    this.reveal = reveal;
  }

  asset(name) {
    const a = this.state.getAsset(name);
    if (a && a.telemetry) this.view.focus(a.telemetry.position.lat, a.telemetry.position.lon, 16);
  }

  /** Centre on object `id`: at `shown` (what the clicked row shows) when given, else at its newest fix. */
  object(id, shown = null) {
    const o = this.state.getObject(id);
    if (!o) return;
    const at = shown || [o.fix.position.lat, o.fix.position.lon];
    this.view.focus(...at);
    this.reveal(id, at); // back to that same point once the cluster is open: a newer fix may have moved the marker
    this.onObject(id);
  }

  /** An alert's position (its `position` or `location`), where it has one. */
  alert(a) {
    const p = a && (a.position || a.location);
    if (p && typeof p.lat === "number") this.view.focus(p.lat, p.lon);
  }
}
