"""Reading a byte stream of concatenated KLV packets: resynchronising on garbage, reporting damage."""

from __future__ import annotations

import logging

from shared.protocols.errors import Problem, ProtocolError, Truncated
from shared.protocols.klv import UL_PREFIX, keys_match
from shared.protocols.st0601 import UAS_LS_KEY, UasLocalSet, Values, decode_span, packet_span

logger = logging.getLogger(__name__)


def _partial_prefix(buf: bytes) -> int:
    """Length of the longest tail of ``buf`` that could be the start of a universal label."""
    for size in range(len(UL_PREFIX) - 1, 0, -1):
        if buf.endswith(UL_PREFIX[:size]):
            return size
    return 0


class KlvStreamReader:
    """Feed bytes in any chunking; get each UAS LS packet with its byte offset in the stream."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self._base = 0
        self.problems: list[Problem] = []
        self.other_packets = 0
        self._skip: tuple[int, int] | None = None

    def feed(self, data: bytes) -> list[tuple[int, UasLocalSet]]:
        """Packets completed by ``data``; damaged ones become problems."""
        return [
            (offset, UasLocalSet(**values, present=frozenset(values), other_items=other))  # type: ignore[arg-type]
            for offset, (values, other) in self.feed_values(data)
        ]

    def feed_values(self, data: bytes) -> list[tuple[int, Values]]:
        """:meth:`feed` as each packet's values by field name and other items (see ``decode_values``)."""
        self._buf.extend(data)
        buf = bytes(self._buf)
        out: list[tuple[int, Values]] = []
        pos = 0
        quiet = 0
        while True:
            found = buf.find(UL_PREFIX, pos)
            if found < 0:
                keep = max(pos, len(buf) - _partial_prefix(buf))
                self._skipped(max(pos, quiet), keep)
                pos = keep
                break
            self._skipped(max(pos, quiet), found)
            pos = found
            try:
                value_at, end = packet_span(buf, pos)
            except Truncated:
                break
            except ProtocolError as exc:
                self._problem(exc)
                pos += 1
                continue
            if not keys_match(buf[pos : pos + 16], UAS_LS_KEY):
                logger.debug("skipping a KLV packet with another key at byte %d", self._base + pos)
                self.other_packets += 1
                pos = end
                continue
            try:
                packet, end = decode_span(buf, pos, value_at, end)
            except ProtocolError as exc:
                self._problem(exc)
                quiet = end
                pos += 1
                continue
            out.append((self._base + pos, packet))
            pos = end
        del self._buf[:pos]
        self._base += pos
        return out

    def finish(self) -> None:
        """Report whatever is left in the buffer at the end of the stream."""
        if self._buf:
            if bytes(self._buf[:4]) == UL_PREFIX:
                self.problems.append(
                    Problem(f"truncated packet at the end ({len(self._buf)} bytes)", offset=self._base, fmt="klv")
                )
            else:
                self._skipped(0, len(self._buf))
        self._base += len(self._buf)
        self._buf.clear()

    def _skipped(self, start: int, stop: int) -> None:
        if stop <= start:
            return
        begin = self._base + start
        if self._skip is not None and self._skip[1] == begin and self.problems[-1].offset == self._skip[0]:
            begin = self._skip[0]
            self.problems.pop()
        self._skip = (begin, self._base + stop)
        self.problems.append(
            Problem(f"skipped {self._skip[1] - begin} bytes that are not KLV", offset=begin, fmt="klv")
        )

    def _problem(self, exc: ProtocolError) -> None:
        offset = None if exc.offset is None else self._base + exc.offset
        self.problems.append(Problem(exc.message, offset=offset, fmt="klv"))
