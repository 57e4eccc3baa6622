"""Batched acknowledgements: the PUBACK bytes paho would send one by one, in one buffer, for this connection only."""

from __future__ import annotations

import paho.mqtt.client as mqtt
from paho.mqtt.enums import CallbackAPIVersion

from shared.bus.acks import Acks


def test_one_buffer_of_pubacks_in_handling_order_without_earlier_connections_ids() -> None:
    client = mqtt.Client(callback_api_version=CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv5)  # never connected
    generation = [2]
    acks = Acks(client, lambda: generation[0])
    for mid, gen in ((7, 2), (300, 1), (256, 2), (65535, 2)):
        acks.add(mid, gen)
    assert len(acks) == 4
    assert acks.flush() == 3
    queued = list(client._out_packet)
    assert len(queued) == 1, "one write for the whole batch"
    assert bytes(queued[0]["packet"]) == b"\x40\x02\x00\x07" + b"\x40\x02\x01\x00" + b"\x40\x02\xff\xff"
    assert len(acks) == 0 and acks.flush() == 0 and len(client._out_packet) == 1


def test_the_same_bytes_as_paho_acknowledging_one_message() -> None:
    ours = mqtt.Client(callback_api_version=CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv5, manual_ack=True)
    paho = mqtt.Client(callback_api_version=CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv5, manual_ack=True)
    acks = Acks(ours, lambda: 0)
    acks.add(4242, 0)
    acks.flush()
    paho.ack(4242, 1)
    assert bytes(ours._out_packet[0]["packet"]) == bytes(paho._out_packet[0]["packet"])
