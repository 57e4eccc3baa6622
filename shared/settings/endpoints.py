"""Endpoint URLs that the settings of more than one process validate the same way."""

from __future__ import annotations

from urllib.parse import urlsplit


def check_tak_url(value: str) -> str:
    """``value`` when it is a TAK endpoint, ``udp://host:port`` or ``tcp://host:port``; else ``ValueError``."""
    parts = urlsplit(value)
    if parts.scheme not in ("udp", "tcp") or not parts.hostname or not parts.port:
        raise ValueError("tak_url must be udp://host:port or tcp://host:port")
    return value
