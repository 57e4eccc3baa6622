"""A real :class:`Bus`, never connected, whose worker path is driven by hand: what it publishes is recorded."""

from __future__ import annotations

import itertools
import struct
import time
from dataclasses import dataclass, field
from typing import Any

import paho.mqtt.client as mqtt

from shared.bus import Bus, BusSettings
from shared.bus.lanes import Inbound
from shared.contracts import topics
from shared.contracts.commands import CommandAck
from shared.contracts.deadletter import DeadLetter


@dataclass
class Sent:
    """One message the bus handed to its MQTT client."""

    topic: str
    payload: bytes
    qos: int
    retain: bool


@dataclass
class BusHarness:
    """Feeds raw messages through a service's real subscriptions (decode, handlers, dead letters, acks)."""

    service: str
    bus: Bus = field(init=False)
    sent: list[Sent] = field(default_factory=list)
    acked: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.bus = Bus(BusSettings(url="mqtt://127.0.0.1:1"), service=self.service, instance="fuzz")
        self._mids = itertools.count(1)
        client: Any = self.bus._client
        client.publish = self._record
        client.ack = lambda mid, qos: self.acked.append(mid)
        client._packet_queue = self._record_pubacks

    def _record(self, topic: str, payload: bytes, qos: int = 0, retain: bool = False) -> Any:
        self.sent.append(Sent(topic, bytes(payload), qos, retain))
        return None

    def _record_pubacks(self, command: int, packet: bytes, _mid: int, _qos: int) -> None:
        """What the bus's batched acknowledgements hand paho: PUBACK packets, back to back."""
        assert command == mqtt.PUBACK, command
        self.acked.extend(mid for _kind, _length, mid in struct.iter_unpack("!BBH", packet))

    def deliver(self, topic: str, payload: bytes, qos: int = 1) -> int:
        """Run one raw message through the bus's worker path, as its lane would; returns its packet id."""
        routes = self.bus._routes(topic)
        assert routes, f"{self.service} is not subscribed to {topic}"
        mid = next(self._mids)
        for _lane, handlers in routes:
            self.bus._work(Inbound(topic, payload, qos, mid, False, 0, time.time(), handlers))
        self.bus._acks.flush()
        return mid

    def dead_letters(self) -> list[DeadLetter]:
        """The dead letters published so far (each validated against its contract)."""
        own = topics.dead_letter(self.service)
        return [DeadLetter.from_json(s.payload) for s in self.sent if s.topic == own]

    def acks(self) -> list[CommandAck]:
        """The command acknowledgements published so far."""
        return [CommandAck.from_json(s.payload) for s in self.sent if topics.parse(s.topic).kind.value == "command_ack"]

    def close(self) -> None:
        """Stop the bus's worker threads."""
        self.bus.stop(timeout=1.0)
