"""Endpoint URLs that the settings of more than one process validate the same way."""

from __future__ import annotations

from urllib.parse import urlsplit


def check_tak_url(value: str) -> str:
    """``value`` when it is a TAK endpoint, ``udp://host:port`` or ``tcp://host:port``; else ``ValueError``."""
    parts = urlsplit(value)
    if parts.scheme not in ("udp", "tcp") or not parts.hostname or not parts.port:
        raise ValueError("tak_url must be udp://host:port or tcp://host:port")
    return value


DEFAULT_PORTS = {"http": 80, "https": 443}


def http_origin(url: str) -> str:
    """``scheme://host:port`` of an http(s) URL, lower-case, the port always given; else ``ValueError``."""
    parts = urlsplit(url)
    scheme = parts.scheme.lower()
    if scheme not in DEFAULT_PORTS or not parts.hostname:
        raise ValueError(f"not an http(s) URL with a host: {url!r}")
    return f"{scheme}://{parts.hostname.lower()}:{parts.port or DEFAULT_PORTS[scheme]}"
