// Officer's commands: POST /commands/<kind>, remember the ids this workstation issued, report outcomes.

export const MAX_OWN_COMMANDS = 200;
const BAD = new Set(["rejected", "failed", "timeout"]);

/** The status level ("ok", "alert", "info") of a command outcome (a CommandAck's status). */
export function outcomeLevel(status) {
  if (BAD.has(status)) return "alert";
  return status === "done" || status === "accepted" ? "ok" : "info";
}

export class Commands {
  /**
   * `api`: the REST client; `onStatus(level, text, detail)`: the command's line in the status bar;
   * `onMessage(text)`: a message the officer must see (refusals).
   */
  constructor(api, { onStatus, onMessage }) {
    this.api = api;
    this.onStatus = onStatus;
    this.onMessage = onMessage;
    this.own = new Set();
  }

  /** Send command `kind` ("zoom", "point", "track/start", ...) with `body`; `what` names it for people. */
  async send(kind, body, what) {
    if (!this.api.mayCommand) {
      this.onMessage("Your role cannot send commands");
      return null;
    }
    try {
      const rec = await this.api.post(`/commands/${kind}`, body);
      this.own.add(rec.id);
      if (this.own.size > MAX_OWN_COMMANDS) this.own.delete(this.own.values().next().value);
      this.onStatus("info", `${what}: ${rec.status}`, rec.id);
      return rec;
    } catch (err) {
      this.onStatus("alert", `${what}: refused`, err.message);
      this.onMessage(`${what} refused: ${err.message}`);
      return null;
    }
  }

  /** A CommandAck from the live stream: reported when this workstation sent the command. */
  acknowledged(ack) {
    if (!this.own.has(ack.command_id)) return;
    const level = outcomeLevel(ack.status);
    this.onStatus(level, `Command ${ack.event}: ${ack.status}`, ack.reason || ack.command_id || "");
    if (level === "alert") this.onMessage(`Command ${ack.status}${ack.reason ? `: ${ack.reason}` : ""}`);
  }
}
