"""What goes wrong with media: damage (skip and go on) and a source that went quiet (reopen)."""

from __future__ import annotations


class MediaError(ValueError):
    """Bytes that cannot be demuxed or decoded (a corrupt packet, a truncated stream); the reader goes on."""


class StreamTimeout(TimeoutError):
    """A live source delivered nothing for its read timeout (the sender stopped or the link is down)."""
