"""Acknowledging handled QoS 1 messages in batches: the PUBACKs of a worker's batch leave in one write.

paho's ``Client.ack`` queues one 4-byte packet and wakes the network thread once per message; a worker
that handled twenty messages would wake it twenty times. :class:`Acks` holds the ids of messages whose
handlers returned and :meth:`Acks.flush` hands them to paho as one buffer of PUBACK packets, the bytes
``Client.ack`` would have sent, in the order the messages were handled.
"""

from __future__ import annotations

import struct
import threading
from collections.abc import Callable

import paho.mqtt.client as mqtt

_PUBACK = struct.Struct("!BBH")
"""A PUBACK with reason code 0 and no properties (MQTT v5 3.4.2.1: both may then be left out): type, length 2, id."""


class Acks:
    """Ids of handled messages, each with the connection it came on, waiting for :meth:`flush`.

    An id from an earlier connection is dropped at flush: it means nothing to the broker now, which
    redelivers that message. Thread-safe: workers add, any thread may flush.
    """

    def __init__(self, client: mqtt.Client, generation: Callable[[], int]) -> None:
        self._client = client
        self._generation = generation
        self._pending: list[tuple[int, int]] = []
        self._lock = threading.Lock()

    def add(self, mid: int, generation: int) -> None:
        """Hold the acknowledgement of message ``mid`` (received on connection ``generation``)."""
        with self._lock:
            self._pending.append((mid, generation))

    def __len__(self) -> int:
        return len(self._pending)

    def flush(self) -> int:
        """Send every held acknowledgement of the current connection in one packet write; returns how many."""
        with self._lock:
            held, self._pending = self._pending, []
        current = self._generation()
        mids = [mid for mid, generation in held if generation == current]
        if mids:
            packet = b"".join(_PUBACK.pack(mqtt.PUBACK, 2, mid) for mid in mids)
            # Client.ack does this once per id (_send_command_with_mid); one buffer wakes the network thread once.
            self._client._packet_queue(mqtt.PUBACK, packet, 0, 0)
        return len(mids)
