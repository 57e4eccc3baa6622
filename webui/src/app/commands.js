// Officer's commands: POST /commands/<kind>, remember the ids this workstation issued, report outcomes.

export const MAX_OWN_COMMANDS = 200;
/** Steps of commands not (yet) known as this workstation's, kept for a POST still in flight: the live stream
 * can bring a command's acknowledgement before the POST that sent it has returned its id. */
export const MAX_EARLY_STEPS = 50;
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
    this.own = new Map(); // command id -> what it is called for people
    this.early = new Map();
  }

  /** Send command `kind` ("zoom", "point", "track/start", ...) with `body`; `what` names it for people. */
  async send(kind, body, what) {
    if (!this.api.mayCommand) {
      this.onMessage("Your role cannot send commands");
      return null;
    }
    try {
      const rec = await this.api.post(`/commands/${kind}`, body);
      this.own.set(rec.id, what);
      if (this.own.size > MAX_OWN_COMMANDS) this.own.delete(this.own.keys().next().value);
      this.onStatus("info", `${what}: ${rec.status}`, rec.id);
      const early = this.early.get(rec.id);
      this.early.delete(rec.id);
      if (early) this.acknowledged(early);
      return rec;
    } catch (err) {
      this.onStatus("alert", `${what}: refused`, err.message);
      this.onMessage(`${what} refused: ${err.message}`);
      return null;
    }
  }

  /** A command step from the live stream (issued, ack, timeout): reported when this workstation sent it. */
  acknowledged(ack) {
    const what = this.own.get(ack.command_id);
    if (what === undefined) {
      this.early.delete(ack.command_id);
      this.early.set(ack.command_id, ack);
      if (this.early.size > MAX_EARLY_STEPS) this.early.delete(this.early.keys().next().value);
      return;
    }
    const level = outcomeLevel(ack.status);
    this.onStatus(level, `${what}: ${ack.status}`, ack.reason || ack.command_id || "");
    if (level === "alert") this.onMessage(`${what} ${ack.status}${ack.reason ? `: ${ack.reason}` : ""}`);
  }
}
