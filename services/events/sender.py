"""Sending CoT datagrams (UDP unicast or multicast) or a CoT stream (TCP, reconnected on failure)."""

from __future__ import annotations

import ipaddress
import logging
import socket
import threading
from urllib.parse import urlsplit

logger = logging.getLogger(__name__)

TCP_TIMEOUT_S = 5.0


class CotSender:
    """``send(xml)`` to the configured endpoint; returns whether it went out."""

    def __init__(self, url: str, *, multicast_ttl: int = 1) -> None:
        parts = urlsplit(url)
        self.scheme = parts.scheme
        self.address = (str(parts.hostname), int(parts.port or 0))
        self.multicast_ttl = multicast_ttl
        self._sock: socket.socket | None = None
        self._lock = threading.Lock()

    def _open(self) -> socket.socket:
        if self.scheme == "udp":
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                if ipaddress.ip_address(self.address[0]).is_multicast:
                    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, self.multicast_ttl)
            except ValueError:
                pass  # a host name: unicast
            return sock
        return socket.create_connection(self.address, timeout=TCP_TIMEOUT_S)

    def send(self, xml: bytes) -> bool:
        """Send one CoT event; a TCP connection that failed is opened again on the next send."""
        with self._lock:
            try:
                if self._sock is None:
                    self._sock = self._open()
                if self.scheme == "udp":
                    self._sock.sendto(xml, self.address)
                else:
                    self._sock.sendall(xml + b"\n")
                return True
            except OSError as exc:
                logger.warning("CoT to %s://%s:%d failed: %s", self.scheme, *self.address, exc)
                self.close_locked()
                return False

    def close_locked(self) -> None:
        """Close the socket (caller holds the lock)."""
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def close(self) -> None:
        """Close the socket."""
        with self._lock:
            self.close_locked()
