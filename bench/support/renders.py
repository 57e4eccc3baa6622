"""What the workstation draws, and when, observed through its DOM (for the benchmarks and the browser tests).

The page carries what it shows: a marker's glyph and a row of the event list name their object (``data-id``)
and the capture time of the fix they show (``data-capture-time`` on the glyph, the row's ``<time datetime>``);
the video overlay's canvas lists the boxes it draws in its fallback content (one item per key with ``data-id``
and ``data-capture-time``). ``RENDER_OBSERVER``, added to a page before it loads, stamps each change of those
on the next animation frame into ``window.__renders`` as ``{kind, id, capture_ms, at_ms}`` (``kind`` one of
``list``, ``marker``, ``box``), keeping the newest ``MAX_RENDERS``.
"""

from __future__ import annotations

MAX_RENDERS = 20_000
RENDER_OBSERVER = (
    r"""
(() => {
  const renders = [];
  window.__renders = renders;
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
      if (renders.length > MAX_RENDERS) renders.splice(0, renders.length - MAX_RENDERS);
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
).replace("MAX_RENDERS", str(MAX_RENDERS))
"""A page init script: every render of a fix into ``window.__renders``."""
