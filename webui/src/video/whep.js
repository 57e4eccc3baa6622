// WHEP client: receive-only video over WebRTC (POST the SDP offer, set the answer, DELETE to leave).

/** Wait until ICE gathering is complete (the servers here take no trickled candidates), or a timeout. */
function gathered(pc, timeoutMs) {
  if (pc.iceGatheringState === "complete") return Promise.resolve();
  return new Promise((resolve) => {
    const done = () => {
      if (pc.iceGatheringState !== "complete") return;
      pc.removeEventListener("icegatheringstatechange", done);
      clearTimeout(timer);
      resolve();
    };
    const timer = setTimeout(() => {
      pc.removeEventListener("icegatheringstatechange", done);
      resolve();
    }, timeoutMs);
    pc.addEventListener("icegatheringstatechange", done);
  });
}

export class WhepSession {
  /** `url`: the camera's WHEP endpoint; `delayMs`: extra receive buffering (boxes catch up with frames). */
  constructor(url, { delayMs = 0, token = null, onState = () => {} } = {}) {
    this.url = url;
    this.delayMs = delayMs;
    this.token = token;
    this.onState = onState;
    this.pc = null;
    this.location = null;
    this.receiver = null;
    this.closed = false;
  }

  headers(type) {
    const h = {};
    if (type) h["Content-Type"] = type;
    if (this.token) h.Authorization = `Bearer ${this.token}`;
    return h;
  }

  /** Connect; resolves with the MediaStream to show. */
  async start() {
    const pc = new RTCPeerConnection({ iceServers: [] });
    this.pc = pc;
    const transceiver = pc.addTransceiver("video", { direction: "recvonly" });
    this.receiver = transceiver.receiver;
    this.setDelay(this.delayMs);
    const stream = new MediaStream();
    pc.addEventListener("track", (ev) => stream.addTrack(ev.track));
    pc.addEventListener("connectionstatechange", () => this.onState(pc.connectionState));
    await pc.setLocalDescription(await pc.createOffer());
    await gathered(pc, 2000);
    const res = await fetch(this.url, {
      method: "POST",
      headers: this.headers("application/sdp"),
      body: pc.localDescription.sdp,
      cache: "no-store",
    });
    if (res.status !== 201) {
      const detail = (await res.text()).slice(0, 200);
      throw new Error(`WHEP answered ${res.status}: ${detail}`);
    }
    const where = res.headers.get("Location");
    this.location = where ? new URL(where, this.url).toString() : null;
    const answer = await res.text();
    if (this.closed) {
      await this.stop();
      throw new Error("closed while connecting");
    }
    await pc.setRemoteDescription({ type: "answer", sdp: answer });
    return stream;
  }

  /** Ask the receiver to hold frames `ms` longer (Chromium's jitterBufferTarget); ignored elsewhere. */
  setDelay(ms) {
    this.delayMs = ms;
    if (this.receiver && "jitterBufferTarget" in this.receiver) {
      try {
        this.receiver.jitterBufferTarget = Math.max(0, Math.min(4000, ms));
      } catch {
        // browsers without the attribute play with their own buffering
      }
    }
  }

  /** End the session: DELETE its resource (best effort) and close the connection. */
  async stop() {
    this.closed = true;
    const location = this.location;
    this.location = null;
    if (this.pc) {
      this.pc.close();
      this.pc = null;
    }
    if (location) {
      try {
        await fetch(location, { method: "DELETE", headers: this.headers(), keepalive: true });
      } catch {
        // the server also ends the session when the connection closes
      }
    }
  }
}
