"""Sending CoT datagrams (UDP unicast or multicast) or a CoT stream (TCP, reopened after a failure)."""

from __future__ import annotations

import ipaddress
import logging
import socket
import threading
import time
from collections.abc import Callable
from urllib.parse import urlsplit

logger = logging.getLogger(__name__)

TCP_TIMEOUT_S = 5.0


class CotSender:
    """``send(xml)`` to the configured endpoint; returns whether it went out.

    A failed TCP connection is opened again on a send at least ``retry_s`` later; sends in between fail at
    once, so a TAK server that is down does not hold up the bus for a connect timeout per message.
    """

    def __init__(
        self,
        url: str,
        *,
        multicast_ttl: int = 1,
        retry_s: float = 2.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        parts = urlsplit(url)
        self.scheme = parts.scheme
        self.address = (str(parts.hostname), int(parts.port or 0))
        self.multicast_ttl = multicast_ttl
        self.retry_s = retry_s
        self._clock = clock
        self._sock: socket.socket | None = None
        self._failed_at: float | None = None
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
        """Send one CoT event."""
        with self._lock:
            if self._sock is None and self._failed_at is not None and self._clock() - self._failed_at < self.retry_s:
                return False
            try:
                if self._sock is None:
                    self._sock = self._open()
                if self.scheme == "udp":
                    self._sock.sendto(xml, self.address)
                else:
                    self._sock.sendall(xml + b"\n")
                self._failed_at = None
                return True
            except OSError as exc:
                logger.warning("CoT to %s://%s:%d failed: %s", self.scheme, *self.address, exc)
                self._close_locked()
                self._failed_at = self._clock()
                return False

    def _close_locked(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def close(self) -> None:
        """Close the socket."""
        with self._lock:
            self._close_locked()
