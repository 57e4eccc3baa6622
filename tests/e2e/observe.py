"""The workstation observed through its DOM, as a user's own automation would: what is drawn, when, where.

The page carries what it shows: a marker's glyph and a row of the event list name their object
(``data-id``) and the capture time of the fix they show (``data-capture-time`` on the glyph, the row's
``<time datetime>``); the video overlay's canvas lists the boxes it draws in its fallback content (one
item per key with ``data-id`` and ``data-capture-time``). ``RENDER_OBSERVER``, added to a page before it
loads, stamps each change of those on the next animation frame into the test's own ``window.__e2eRenders``.
"""

from __future__ import annotations

from typing import Any

RENDER_OBSERVER = r"""
(() => {
  const renders = [];
  window.__e2eRenders = renders;
  const SELECTOR = "[data-capture-time], time[datetime]";
  const kindOf = (node) =>
    node.closest("#event-list") ? "list"
    : node.closest(".leaflet-marker-pane") ? "marker"
    : node.closest("canvas") ? "box" : null;
  const record = (node) => {
    const item = node.closest("[data-id]");
    const time = node.dataset.captureTime || node.getAttribute("datetime");
    const kind = kindOf(node);
    if (!item || !time || !kind) return;
    const capture = Date.parse(time);
    const id = item.dataset.id;
    requestAnimationFrame(() => {
      renders.push({ kind, id, capture_ms: capture, at_ms: Date.now() });
      if (renders.length > 20000) renders.splice(0, renders.length - 20000);
    });
  };
  new MutationObserver((mutations) => {
    for (const m of mutations) {
      if (m.type === "attributes") {
        if (m.target.isConnected) record(m.target);
        continue;
      }
      for (const n of m.addedNodes) {
        if (n.nodeType !== Node.ELEMENT_NODE) continue;
        if (n.matches(SELECTOR)) record(n);
        for (const c of n.querySelectorAll(SELECTOR)) record(c);
      }
    }
  }).observe(document, {
    subtree: true, childList: true, attributes: true, attributeFilter: ["data-capture-time", "datetime"],
  });
})();
"""


def renders(page: Any, kind: str | None = None, ident: str | None = None) -> list[dict[str, Any]]:
    """The render stamps so far ({kind, id, capture_ms, at_ms}), of one ``kind`` and id where given."""
    records: list[dict[str, Any]] = page.evaluate(
        "([k, i]) => window.__e2eRenders.filter((r) => (k === null || r.kind === k) && (i === null || r.id === i))",
        [kind, ident],
    )
    return records


def marker_centre(page: Any, ident: str) -> tuple[float, float] | None:
    """Page coordinates of the centre of object ``ident``'s marker, or None when it is not on the map."""
    centre = page.evaluate(
        """(id) => {
          const glyph = document.querySelector(`.leaflet-marker-pane [data-id="${CSS.escape(id)}"]`);
          const icon = glyph && glyph.closest(".leaflet-marker-icon");
          if (!icon) return null;
          const r = icon.getBoundingClientRect();
          return [r.x + r.width / 2, r.y + r.height / 2];
        }""",
        ident,
    )
    return None if centre is None else (float(centre[0]), float(centre[1]))


def map_centre(page: Any) -> tuple[float, float]:
    """Page coordinates of the centre of the map."""
    box = page.locator("#map").bounding_box()
    assert box is not None
    return box["x"] + box["width"] / 2, box["y"] + box["height"] / 2


def video_state(page: Any) -> dict[str, Any]:
    """The video element's playback as the browser reports it (time, decoded frames, size)."""
    state: dict[str, Any] = page.evaluate(
        """(() => {
          const v = document.querySelector("video.video");
          const q = v.getVideoPlaybackQuality();
          return { time: v.currentTime, frames: q.totalVideoFrames, width: v.videoWidth, height: v.videoHeight };
        })()"""
    )
    return state


def overlay_items(page: Any) -> list[dict[str, str]]:
    """What the video overlay says it draws: [{id, capture_time, text}]."""
    items: list[dict[str, str]] = page.evaluate(
        """[...document.querySelectorAll("canvas.overlay li[data-id]")].map((li) =>
          ({ id: li.dataset.id, capture_time: li.dataset.captureTime || "", text: li.textContent }))"""
    )
    return items
