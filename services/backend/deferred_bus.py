"""A bus whose QoS 1 deliveries are acknowledged when a sink says they are stored, not when a handler returns.

``shared.bus.Bus`` acknowledges each message after its handler returns, one message at a time; batching
writes needs the acknowledgement later, from the writer thread. This subclass replaces only the worker
step (``Bus._work``): validation, rejection, dead letters and the stale-connection check stay the bus's own.
"""

from __future__ import annotations

import functools
import logging
import threading
from collections.abc import Callable
from typing import cast

from shared.bus import Bus, Delivery
from shared.bus.client import Handler
from shared.bus.delivery import RejectedMessage, decode
from shared.bus.lanes import Inbound
from shared.contracts import topics

logger = logging.getLogger(__name__)

Ack = Callable[[], None]
Sink = Callable[[Delivery, Ack], None]
RejectListener = Callable[[str, str], None]


def topic_kind(topic: str) -> str:
    """The topic kind's name, or ``unknown`` for a topic outside the tree."""
    try:
        return topics.parse(topic).kind.value
    except topics.TopicError:
        return "unknown"


class DeferredAckBus(Bus):
    """``subscribe_deferred(filter, sink)``: the sink gets each valid delivery and the callback that acks it."""

    on_reject: RejectListener | None = None

    def subscribe_deferred(self, topic_filter: str, sink: Sink, *, share_group: str | None = None) -> None:
        """Hand every valid message on ``topic_filter`` to ``sink(delivery, ack)``; ``ack`` may run on any thread."""
        self.subscribe(topic_filter, cast(Handler, sink), share_group=share_group)

    def _work(self, item: Inbound) -> None:
        if len(item.payload) > self.settings.max_payload_bytes:
            self._count("oversized")
            self._refuse(item, f"payload of {len(item.payload)} bytes exceeds the size limit")
            return
        try:
            delivery = decode(item.topic, item.payload, item.retained, item.received_at)
        except RejectedMessage as exc:
            self._refuse(item, str(exc))
            return
        ack = self._countdown(item, len(item.handlers))
        for sink in item.handlers:
            cast(Sink, sink)(delivery, ack)

    def _refuse(self, item: Inbound, reason: str) -> None:
        if self.on_reject is not None:
            self.on_reject(topic_kind(item.topic), reason)
        self._reject(item, reason)

    def _countdown(self, item: Inbound, sinks: int) -> Ack:
        """An ack that reaches the broker once every sink of the message has called it."""
        left = [sinks]
        lock = threading.Lock()
        send = functools.partial(self._ack, item.mid, item.qos, item.generation)

        def ack() -> None:
            with lock:
                left[0] -= 1
                done = left[0] == 0
            if done:
                self._count("handled")
                send()

        return ack
