"""A transport stream over UDP: whole 188-byte packets, at most seven to a datagram (1316 bytes, the usual size).

:class:`DatagramSink` is the file object a muxer writes to; :class:`DatagramSource` is the file object a
demuxer reads from (a bound socket, unicast or a multicast group), raising :class:`StreamTimeout` when
nothing arrived for its timeout, so a dead sender ends a read instead of hanging it.
"""

from __future__ import annotations

import logging
import socket
import struct
import threading

from shared.media.errors import StreamTimeout

logger = logging.getLogger(__name__)

TS_PACKET_BYTES = 188
DATAGRAM_BYTES = 7 * TS_PACKET_BYTES
MAX_DATAGRAM = 65_535
RECEIVE_BUFFER = 4 * 1024 * 1024
WAKE_S = 0.25
"""How often a blocked read looks at its stop flag."""


def parse_address(text: str) -> tuple[str, int]:
    """``host:port`` as a socket address; ValueError when malformed."""
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f"not host:port: {text!r}")
    return host, int(port)


class DatagramSink:
    """Sends what a muxer writes to one address, in datagrams of at most seven TS packets.

    A write is sent at once (the muxer flushes after every packet), so no frame waits for the next. Send
    errors (no route, a full buffer) are counted and logged once; the muxer never sees them: a live stream
    goes on whether or not anyone listens.
    """

    def __init__(self, address: tuple[str, int]) -> None:
        self.address = address
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.datagrams = 0
        self.bytes = 0
        self.errors = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        """Send ``data`` (any length; cut at 1316 bytes); returns its length."""
        view = memoryview(data)
        for start in range(0, len(view), DATAGRAM_BYTES):
            chunk = view[start : start + DATAGRAM_BYTES]
            try:
                self.sock.sendto(chunk, self.address)
            except OSError as exc:
                self.errors += 1
                if self.errors == 1:
                    logger.warning("UDP %s:%d: cannot send: %s", *self.address, exc)
                continue
            self.datagrams += 1
            self.bytes += len(chunk)
        return len(view)

    def flush(self) -> None:
        """Nothing is held back."""
        return None

    def close(self) -> None:
        """Close the socket."""
        self.sock.close()


class DatagramSource:
    """A bound UDP socket read as a byte stream (datagram payloads back to back); one use: after a timeout or
    a wake it stays at its end, and the reader opens a new one."""

    def __init__(self, host: str, port: int, *, group: str | None = None, timeout_s: float = 5.0) -> None:
        self.timeout_s = timeout_s
        self.datagrams = 0
        self.bytes = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            if group is not None:  # several receivers of one multicast group; a unicast port is one receiver's
                self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER)
            self.sock.bind((group or host, port))
            if group is not None:
                membership = struct.pack("4s4s", socket.inet_aton(group), socket.inet_aton(host or "0.0.0.0"))
                self.sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
        except OSError:
            self.sock.close()
            raise
        self.sock.settimeout(min(WAKE_S, timeout_s))
        self.port = int(self.sock.getsockname()[1])
        self._pending = b""
        self._ended = False
        self._stop = threading.Event()

    def read(self, size: int = -1) -> bytes:
        """Up to ``size`` bytes: what is left of the last datagram, else the next one (blocking).

        Raises :class:`StreamTimeout` after ``timeout_s`` without a datagram, EOFError once woken; after
        either, reads return nothing (end of stream), so a demuxer that reads again does not wait again.
        """
        if self._ended:
            return b""
        if not self._pending:
            self._pending = self._receive()
        if size < 0 or size >= len(self._pending):
            out, self._pending = self._pending, b""
        else:
            out, self._pending = self._pending[:size], self._pending[size:]
        return out

    def _receive(self) -> bytes:
        try:
            return self._wait()
        except (StreamTimeout, EOFError):
            self._ended = True
            raise

    def _wait(self) -> bytes:
        waited = 0.0
        step = self.sock.gettimeout() or WAKE_S
        while True:
            if self._stop.is_set():
                raise EOFError("the source was stopped")
            try:
                data, _ = self.sock.recvfrom(MAX_DATAGRAM)
            except TimeoutError:
                waited += step
                if waited >= self.timeout_s:
                    raise StreamTimeout(f"no datagram on UDP port {self.port} for {self.timeout_s:g} s") from None
                continue
            if data:
                self.datagrams += 1
                self.bytes += len(data)
                return data

    def wake(self) -> None:
        """Make a blocked read end soon (from any thread)."""
        self._stop.set()

    def close(self) -> None:
        """Close the socket."""
        self._stop.set()
        self.sock.close()
