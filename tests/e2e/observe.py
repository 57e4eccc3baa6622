"""The workstation observed through its DOM, as a user's own automation would: what is drawn, when, where.

The render stamps come from ``bench.support.renders.RENDER_OBSERVER`` (added to the page by the conftest).
"""

from __future__ import annotations

from typing import Any


def renders(page: Any, kind: str | None = None, ident: str | None = None) -> list[dict[str, Any]]:
    """The render stamps so far ({kind, id, capture_ms, at_ms}), of one ``kind`` and id where given."""
    records: list[dict[str, Any]] = page.evaluate(
        "([k, i]) => window.__renders.filter((r) => (k === null || r.kind === k) && (i === null || r.id === i))",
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
