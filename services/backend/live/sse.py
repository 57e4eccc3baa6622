"""Server-Sent Events framing of stream entries, with keep-alive comments."""

from __future__ import annotations

import time
from collections.abc import Iterator

from services.backend.live.hub import Entry, StreamHub
from services.backend.metrics import Metrics

RETRY_MS = 2000


def frame(entry: Entry) -> str:
    """One event: ``id`` is the store sequence number, ``event`` the channel, ``data`` one JSON line."""
    return f"id: {entry.seq}\nevent: {entry.channel}\ndata: {entry.data}\n\n"


def events(hub: StreamHub, *, after: int, channels: list[str], keepalive_s: float, metrics: Metrics) -> Iterator[str]:
    """The event stream of one client, from sequence number ``after`` on, until it disconnects."""
    metrics.stream_clients.inc()
    hub.attach()
    try:
        yield f"retry: {RETRY_MS}\n: stream from {after}\n\n"
        quiet_since = time.monotonic()
        while not hub.stopping:
            entries, after = hub.read(after, channels, timeout=keepalive_s)
            if entries:
                yield "".join(frame(e) for e in entries)
                quiet_since = time.monotonic()
            elif time.monotonic() - quiet_since >= keepalive_s:
                yield ": keepalive\n\n"
                quiet_since = time.monotonic()
    finally:
        hub.detach()
        metrics.stream_clients.dec()
