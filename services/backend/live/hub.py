"""Follows the store's stream sequence and fans new entries out to live-stream clients.

Writers take sequence numbers before they write, so a number may become visible after a higher one.
The hub delivers in order: it waits up to ``gap_grace_s`` for a missing number, then skips it (a writer
that died, or a duplicate that was never stored). Clients resuming from an older id read the store.
"""

from __future__ import annotations

import bisect
import json
import logging
import threading
import time
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass

from pymongo.errors import PyMongoError

from services.backend.live.channels import CHANNELS
from services.backend.store import sequence, stream
from services.backend.store.database import Db

logger = logging.getLogger(__name__)

READ_LIMIT = 1000


@dataclass(frozen=True, slots=True)
class Entry:
    """One stream entry, rendered once for every client."""

    seq: int
    channel: str
    data: str


class StreamHub:
    """Keeps the newest entries in memory; ``read`` waits for entries after a sequence number."""

    def __init__(self, db: Db, *, poll_s: float, gap_grace_s: float, buffer: int) -> None:
        self.db = db
        self.poll_s = poll_s
        self.gap_grace_s = gap_grace_s
        self.head = 0
        self._entries: deque[Entry] = deque(maxlen=buffer)
        self._cond = threading.Condition()
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self._gap_since: float | None = None
        self._thread: threading.Thread | None = None
        self._clients = 0

    @property
    def stopping(self) -> bool:
        """Whether the hub is shutting down."""
        return self._stopping.is_set()

    def start(self) -> None:
        """Begin at the current end of the stream and follow it."""
        self.head = sequence.current(self.db)
        self._thread = threading.Thread(target=self._run, name="backend-stream-hub", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop following; waiting clients are released."""
        self._stopping.set()
        self._wake.set()
        with self._cond:
            self._cond.notify_all()
        if self._thread is not None:
            self._thread.join(5)

    def wake(self) -> None:
        """Look for new entries now (called by local writers)."""
        self._wake.set()

    def attach(self) -> None:
        """A client starts reading: the hub reads and keeps entries while any client is attached."""
        with self._cond:
            self._clients += 1
        self._wake.set()

    def detach(self) -> None:
        """A client stopped reading."""
        with self._cond:
            self._clients -= 1

    def _run(self) -> None:
        while not self._stopping.is_set():
            self._wake.wait(self.poll_s)
            self._wake.clear()
            try:
                more = True  # poll() says whether a full batch came back, i.e. whether more may be waiting
                while more and not self._stopping.is_set():
                    more = self.poll()
            except PyMongoError as exc:
                logger.warning("live stream cannot read the store: %s", exc)

    def _render(self, seq: int, collection: str, doc: dict[str, object]) -> Entry | None:
        channel = next((c for c in CHANNELS.values() if c.collection == collection), None)
        if channel is None:
            return None
        try:
            data = channel.render(doc)
        except (ValueError, KeyError, TypeError):
            logger.exception("cannot render %s entry %s", collection, seq)
            return None
        return Entry(seq, channel.name, json.dumps(data, separators=(",", ":"), default=str))

    def _gap_expired(self, now: float) -> bool:
        """Whether the first missing number after ``head`` has been missing for the grace time."""
        if self._gap_since is None:
            self._gap_since = now
        if now - self._gap_since >= self.gap_grace_s:
            self._gap_since = None
            return True
        return False

    def poll(self) -> bool:
        """Take what follows ``head`` in order (waiting out gaps); returns whether more is waiting."""
        top = sequence.current(self.db)
        if top <= self.head:
            return False
        if not self._clients:
            with self._cond:
                self._entries.clear()  # nobody reads: skip ahead; a later resume reads the store
                self.head = top
                self._gap_since = None
            return False
        collections = {c.collection for c in CHANNELS.values()}
        found = stream.entries(self.db, collections=collections, after=self.head, upto=top, limit=READ_LIMIT)
        now = time.monotonic()
        expected = self.head + 1
        accepted: list[Entry] = []
        blocked = False
        for seq, collection, doc in found:
            if seq > expected:
                if not self._gap_expired(now):
                    blocked = True
                    break
                logger.debug("live stream skips %d..%d", expected, seq - 1)
            else:
                self._gap_since = None
            entry = self._render(seq, collection, doc)
            if entry is not None:
                accepted.append(entry)
            expected = seq + 1
        more = len(found) >= READ_LIMIT
        if not blocked and not more and expected <= top and self._gap_expired(now):
            logger.debug("live stream skips %d..%d", expected, top)
            expected = top + 1
        if expected - 1 > self.head:
            with self._cond:
                self._entries.extend(accepted)
                self.head = expected - 1
                self._cond.notify_all()
        return more and not blocked

    def read(self, after: int, channels: Iterable[str], timeout: float) -> tuple[list[Entry], int]:
        """Entries of ``channels`` after ``after`` (waiting up to ``timeout``), and the new position."""
        wanted = set(channels)
        with self._cond:
            if after >= self.head:
                self._cond.wait_for(lambda: self.head > after or self._stopping.is_set(), timeout)
            head = self.head
            oldest = self._entries[0].seq if self._entries else head + 1
            if after + 1 >= oldest or after >= head:
                seqs = [e.seq for e in self._entries]
                start = bisect.bisect_right(seqs, after)
                items = list(self._entries)[start:]
                return [e for e in items if e.channel in wanted], max(after, head)
        return self._from_store(after, head, wanted)

    def _from_store(self, after: int, head: int, wanted: set[str]) -> tuple[list[Entry], int]:
        collections = {c.collection for c in CHANNELS.values() if c.name in wanted}
        found = stream.entries(self.db, collections=collections, after=after, upto=head, limit=READ_LIMIT)
        entries = [e for e in (self._render(*item) for item in found) if e is not None]
        position = found[-1][0] if len(found) >= READ_LIMIT else head
        return entries, position
