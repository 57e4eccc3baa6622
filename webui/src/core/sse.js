// Server-Sent Events over fetch: bearer header, Last-Event-ID resume, reconnect with capped backoff.

import { Emitter } from "./emitter.js";

/** Parses the text/event-stream format incrementally; `onMessage({event, data, id})` per dispatch. */
export class SseParser {
  constructor(onMessage, onRetry) {
    this.onMessage = onMessage;
    this.onRetry = onRetry || (() => {});
    this.buffer = "";
    this.reset();
  }

  reset() {
    this.event = "";
    this.data = [];
    this.id = null;
  }

  push(chunk) {
    this.buffer += chunk;
    let start = 0;
    for (;;) {
      const nl = this.buffer.indexOf("\n", start);
      if (nl < 0) break;
      let line = this.buffer.slice(start, nl);
      if (line.endsWith("\r")) line = line.slice(0, -1);
      start = nl + 1;
      this.line(line);
    }
    this.buffer = this.buffer.slice(start);
  }

  line(line) {
    if (line === "") {
      if (this.data.length) this.onMessage({ event: this.event || "message", data: this.data.join("\n"), id: this.id });
      this.reset();
      return;
    }
    if (line.startsWith(":")) return;
    const colon = line.indexOf(":");
    const field = colon < 0 ? line : line.slice(0, colon);
    let value = colon < 0 ? "" : line.slice(colon + 1);
    if (value.startsWith(" ")) value = value.slice(1);
    if (field === "event") this.event = value;
    else if (field === "data") this.data.push(value);
    else if (field === "id" && !value.includes("\0")) this.id = value;
    else if (field === "retry" && /^\d+$/.test(value)) this.onRetry(Number(value));
  }
}

/** Delay before reconnect attempt `n` (0-based): doubling from `base` to `cap`, with jitter. */
export function backoff(n, base = 500, cap = 15000, random = Math.random) {
  const d = Math.min(cap, base * 2 ** Math.min(n, 16));
  return Math.round(d * (0.5 + 0.5 * random()));
}

/**
 * A live stream that stays connected: emits "message" ({event, data, id}), "state" ("connecting",
 * "open", "retrying", "closed") and "unauthorized". Resumes after the last id it saw.
 */
export class LiveStream extends Emitter {
  constructor(url, headers, { idleMs = 45000 } = {}) {
    super();
    this.url = url;
    this.headers = headers;
    this.idleMs = idleMs;
    this.lastId = null;
    this.failures = 0;
    this.running = false;
    this.controller = null;
    this.timer = null;
  }

  start() {
    if (this.running) return;
    this.running = true;
    this.connect();
  }

  stop() {
    this.running = false;
    clearTimeout(this.timer);
    if (this.controller) this.controller.abort();
    this.emit("state", "closed");
  }

  schedule() {
    if (!this.running) return;
    const delay = backoff(this.failures++);
    this.emit("state", "retrying", delay);
    this.timer = setTimeout(() => this.connect(), delay);
  }

  async connect() {
    if (!this.running) return;
    this.emit("state", "connecting");
    const controller = new AbortController();
    this.controller = controller;
    let idle = null;
    const touch = () => {
      clearTimeout(idle);
      idle = setTimeout(() => controller.abort(), this.idleMs);
    };
    try {
      const headers = { Accept: "text/event-stream", ...this.headers() };
      if (this.lastId !== null) headers["Last-Event-ID"] = this.lastId;
      touch();
      const res = await fetch(this.url, { headers, signal: controller.signal, cache: "no-store" });
      if (res.status === 401 || res.status === 403) {
        this.running = false;
        this.emit("unauthorized", res.status);
        this.emit("state", "closed");
        return;
      }
      if (!res.ok || !res.body) throw new Error(`stream answered ${res.status}`);
      this.failures = 0;
      this.emit("state", "open");
      const parser = new SseParser((m) => {
        if (m.id !== null) this.lastId = m.id;
        this.emit("message", m);
      });
      const reader = res.body.pipeThrough(new TextDecoderStream()).getReader();
      for (;;) {
        const { value, done } = await reader.read();
        if (done) break;
        touch();
        parser.push(value);
      }
      throw new Error("stream ended");
    } catch (err) {
      if (!this.running) return;
      this.emit("error", err);
      this.schedule();
    } finally {
      clearTimeout(idle);
    }
  }
}
