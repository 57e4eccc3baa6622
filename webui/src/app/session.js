// Logging in and out: the login dialog until there is a session, `onBegin` with one, `onEnd` without.

import { loginDialog } from "../ui/dialogs.js";

export class SessionFlow {
  /** `onBegin()` runs once a user is logged in (async); `onEnd()` when the session ends. */
  constructor(api, { onBegin, onEnd }) {
    this.api = api;
    this.onBegin = onBegin;
    this.login = loginDialog(api, () => this.onBegin());
    api.on("session", (s) => {
      if (s) return;
      onEnd();
      this.login.showModal();
    });
  }

  /** Resume the session saved in this tab when the back end still accepts it, else ask to log in. */
  async resume() {
    if (!this.api.token) {
      this.login.showModal();
      return;
    }
    try {
      await this.api.get("/auth/me");
    } catch {
      await this.api.logout(false);
      return;
    }
    await this.onBegin();
  }
}
