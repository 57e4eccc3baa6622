// Centring the map on what the officer picked: an asset, an object (also selected in the event list), an alert.

export class MapFocus {
  /**
   * `view`: the MapView; `state`: the store; `onObject(id)`: an object was focused (select it in lists);
   * `reveal(id)`: show that object's own marker where a cluster holds it.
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

  object(id) {
    const o = this.state.getObject(id);
    if (!o) return;
    this.view.focus(o.fix.position.lat, o.fix.position.lon);
    this.reveal(id);
    this.onObject(id);
  }

  /** An alert's position (its `position` or `location`), where it has one. */
  alert(a) {
    const p = a && (a.position || a.location);
    if (p && typeof p.lat === "number") this.view.focus(p.lat, p.lon);
  }
}
