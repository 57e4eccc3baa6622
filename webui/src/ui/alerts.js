// Alerts: a live list with acknowledge; shown only where the back end has the routes.

import { el, setText } from "../core/dom.js";
import { clock, ms } from "../core/format.js";

/** The acknowledge route of the back end's OpenAPI document ("/alerts/{id}/ack..."), or null. */
export function ackRoute(paths, base) {
  for (const p of paths || []) {
    const m = p.startsWith(`${base}/alerts/{`) && /\/(ack|acknowledge)$/.test(p);
    if (m) return p.slice(base.length);
  }
  return null;
}

export function isOpen(a) {
  return !(a.acknowledged || a.acknowledged_at || a.acknowledged_by || a.state === "acknowledged");
}

export function alertText(a) {
  const what = a.kind || a.type || a.rule || "alert";
  const detail = a.message || a.reason || a.description || "";
  return detail ? `${what}: ${detail}` : String(what);
}

export class AlertPanel {
  /** `onFocus(alert)`: the officer picked an alert; `onChange(open)`: the count of open alerts changed. */
  constructor(root, api, state, { onFocus, onChange }) {
    this.api = api;
    this.state = state;
    this.onFocus = onFocus;
    this.onChange = onChange;
    this.root = root;
    this.rows = new Map();
    this.list = el("ol", { class: "alert-list", attrs: { id: "alert-list" } });
    this.count = el("span", { class: "count", text: "0" });
    root.append(el("div", { class: "panel-head" }, el("h2", { text: "Alerts" }), this.count), this.list);
    this.enabled = false;
    state.on("alert", (a) => this.update(a));
  }

  /** Turn on when the back end lists alerts; returns whether it does. */
  async enable() {
    this.ack = ackRoute(this.api.paths, this.api.base);
    this.enabled = this.api.has("/alerts");
    this.root.hidden = !this.enabled;
    if (!this.enabled) return false;
    try {
      const page = await this.api.get("/alerts", { limit: 100 });
      for (const a of (page.items || []).slice().reverse()) this.state.applyAlert(a);
    } catch (err) {
      console.warn("alerts unavailable", err.message);
    }
    return true;
  }

  update(a) {
    let r = this.rows.get(a.id);
    if (!r) {
      const text = el("span", { class: "alert-text" });
      const when = el("time", { class: "alert-time" });
      const btn = el("button", { class: "cmd ack", text: "Acknowledge", attrs: { type: "button" } });
      btn.disabled = !this.api.mayCommand;
      btn.addEventListener("click", (ev) => {
        ev.stopPropagation();
        this.acknowledge(a.id);
      });
      const li = el("li", { class: "alert", attrs: { "data-id": a.id } }, when, text, btn);
      li.addEventListener("click", () => this.onFocus(this.state.alerts.get(a.id)));
      r = { li, text, when, btn };
      this.rows.set(a.id, r);
      this.list.prepend(r.li);
      while (this.rows.size > 200) {
        const [id, old] = this.rows.entries().next().value;
        old.li.remove();
        this.rows.delete(id);
      }
    }
    setText(r.text, alertText(a));
    setText(r.when, clock(ms(a.raised_at || a.time || a.timestamp)));
    const open = isOpen(a);
    r.li.classList.toggle("open", open);
    r.li.classList.toggle(`severity-${a.severity || "warning"}`, true);
    r.btn.hidden = !open;
    this.refreshCount();
  }

  /** Whether the user may acknowledge (officer or admin): the buttons follow. */
  setCommand(allowed) {
    for (const r of this.rows.values()) r.btn.disabled = !allowed;
  }

  openAlerts() {
    return [...this.state.alerts.values()].filter(isOpen);
  }

  refreshCount() {
    const n = this.openAlerts().length;
    setText(this.count, String(n));
    if (this.enabled) this.onChange(n);
  }

  async acknowledge(id) {
    if (!this.ack) return;
    try {
      const updated = await this.api.post(this.ack.replace(/\{[^}]+\}/, encodeURIComponent(id)), {});
      this.state.applyAlert(updated && updated.id ? updated : { ...this.state.alerts.get(id), acknowledged: true });
    } catch (err) {
      console.warn("acknowledge refused", err.message);
    }
  }

  acknowledgeOldest() {
    const open = this.openAlerts();
    if (open.length) this.acknowledge(open[0].id);
  }
}
