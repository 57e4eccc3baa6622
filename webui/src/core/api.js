// REST client of the back end's /api/v1: bearer session token, JSON errors with stable codes.

import { Emitter } from "./emitter.js";

const TOKEN_KEY = "inus.session";

/** An error response of the API: HTTP status, stable code and message. */
export class ApiError extends Error {
  constructor(status, code, message) {
    super(message);
    this.status = status;
    this.code = code;
  }
}

export class Api extends Emitter {
  constructor(base = "/api/v1") {
    super();
    this.base = base;
    this.session = null;
    this.paths = null;
    try {
      const saved = JSON.parse(sessionStorage.getItem(TOKEN_KEY) || "null");
      if (saved && Date.parse(saved.expires_at) > Date.now()) this.session = saved;
    } catch {
      this.session = null;
    }
  }

  get token() {
    return this.session ? this.session.token : null;
  }

  get user() {
    return this.session ? this.session.user : null;
  }

  /** Whether the logged-in user may send commands (officer or admin). */
  get mayCommand() {
    const role = this.user ? this.user.role : null;
    return role === "officer" || role === "admin";
  }

  headers(extra = {}) {
    const h = { Accept: "application/json", ...extra };
    if (this.token) h.Authorization = `Bearer ${this.token}`;
    return h;
  }

  url(path, params) {
    const u = new URL(this.base + path, window.location.href);
    if (params) {
      for (const [k, v] of Object.entries(params)) {
        if (v === undefined || v === null || v === "") continue;
        u.searchParams.set(k, Array.isArray(v) ? v.join(",") : String(v));
      }
    }
    return u.toString();
  }

  async request(method, path, { params, body, signal, raw = false } = {}) {
    const init = { method, headers: this.headers(), signal, cache: "no-store" };
    if (body !== undefined) {
      init.headers["Content-Type"] = "application/json";
      init.body = JSON.stringify(body);
    }
    const res = await fetch(this.url(path, params), init);
    if (!res.ok) {
      let code = "http_error";
      let message = res.statusText || `HTTP ${res.status}`;
      try {
        const data = await res.json();
        if (data && data.error) ({ code, message } = data.error);
      } catch {
        // a body that is not JSON keeps the status text
      }
      if (res.status === 401 && this.session) this.logout(false);
      throw new ApiError(res.status, code, message);
    }
    if (raw) return res;
    if (res.status === 204) return null;
    return res.json();
  }

  get(path, params, opts = {}) {
    return this.request("GET", path, { ...opts, params });
  }

  post(path, body) {
    return this.request("POST", path, { body });
  }

  patch(path, body) {
    return this.request("PATCH", path, { body });
  }

  delete(path) {
    return this.request("DELETE", path);
  }

  async login(username, password) {
    const data = await this.request("POST", "/auth/login", { body: { username, password } });
    this.session = { token: data.token, expires_at: data.expires_at, user: data.user };
    sessionStorage.setItem(TOKEN_KEY, JSON.stringify(this.session));
    this.emit("session", this.session);
    return data;
  }

  /** End the session (tell the back end unless it already refused the token). */
  async logout(tell = true) {
    const had = this.session;
    if (tell && had) {
      try {
        await this.request("POST", "/auth/logout");
      } catch {
        // the session ends here whatever the back end says
      }
    }
    this.session = null;
    sessionStorage.removeItem(TOKEN_KEY);
    this.emit("session", null);
  }

  /** The API's paths from its OpenAPI document: optional features show only where their routes exist. */
  async discover() {
    try {
      const doc = await this.request("GET", "/openapi.json");
      this.paths = new Set(Object.keys(doc.paths || {}));
    } catch {
      this.paths = new Set();
    }
    return this.paths;
  }

  has(path) {
    return Boolean(this.paths && this.paths.has(this.base + path));
  }
}
