// Object snapshots fetched with the session token and shown as object URLs (revoked when evicted).

export class Snapshots {
  constructor(api, max = 100) {
    this.api = api;
    this.max = max;
    this.cache = new Map();
  }

  /** Whether the back end serves snapshots at all (from its OpenAPI document). */
  get available() {
    return this.api.has("/objects/{event_id}/snapshot");
  }

  /** Put object `id`'s snapshot into `img` (once fetched); nothing when there is none. */
  async show(id, img) {
    let url = this.cache.get(id);
    if (url === undefined) {
      this.cache.set(id, null);
      try {
        const res = await this.api.request("GET", `/objects/${encodeURIComponent(id)}/snapshot`, { raw: true });
        url = res.status === 204 ? null : URL.createObjectURL(await res.blob()); // 204: no snapshot yet
      } catch {
        url = null;
      }
      this.cache.set(id, url);
      this.evict();
    }
    if (url) {
      img.src = url;
      img.hidden = false;
    }
  }

  evict() {
    while (this.cache.size > this.max) {
      const [key, url] = this.cache.entries().next().value;
      this.cache.delete(key);
      if (url) URL.revokeObjectURL(url);
    }
  }
}
