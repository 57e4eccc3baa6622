"""One hostile message per service through the real broker: the service's own bus refuses it, counts it and
publishes the dead letter on the service's dead-letter topic, where a consumer receives it."""

from __future__ import annotations

import contextlib
import queue
import time
import uuid
from collections.abc import Callable, Iterator

import paho.mqtt.client as mqtt
import pytest
from paho.mqtt.enums import CallbackAPIVersion

from shared.bus import Bus, BusSettings, Delivery
from shared.contracts import topics
from shared.contracts.deadletter import DeadLetter
from shared.contracts.topics import CommandKind, TopicKind
from tests.fixtures.mosquitto import DevBroker
from tests.fuzz import payloads
from tests.fuzz import test_handlers as services
from tests.fuzz.harness import BusHarness

pytestmark = pytest.mark.broker

WAIT_S = 10.0
HOSTILE: dict[str, tuple[Callable[[], contextlib.AbstractContextManager[tuple[object, ...]]], str, bytes]] = {
    "detection": (services.detection, payloads.topic_for(TopicKind.FRAMES), b"INF1\xff\xff\xff\xff"),
    "tracking": (
        services.tracking,
        payloads.topic_for(TopicKind.COMMAND, CommandKind.TRACK_START),
        b'{"id": "c1", "kind": "track_start", "box": "everything"}',
    ),
    "usv_fusion": (services.fusion, payloads.topic_for(TopicKind.LIDAR_SCANS), b"INL1\x00\x00\x00\x02{}"),
    "localization": (services.localization, payloads.topic_for(TopicKind.DETECTIONS), b'{"frame": [1, 2, 3]'),
}


@contextlib.contextmanager
def raw_client(broker: DevBroker) -> Iterator[mqtt.Client]:
    client = mqtt.Client(callback_api_version=CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv5)
    client.connect(broker.host, broker.port)
    client.loop_start()
    try:
        yield client
    finally:
        client.disconnect()
        client.loop_stop()


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_a_hostile_message_is_dead_lettered_through_the_broker(name: str, mqtt_dev_broker: DevBroker) -> None:
    build, topic, payload = HOSTILE[name]
    settings = BusSettings(url=mqtt_dev_broker.url)
    letters: queue.Queue[Delivery] = queue.Queue()
    consumer = Bus(settings, service="backend", instance=uuid.uuid4().hex[:8], persistent=False)
    consumer.subscribe(topics.dead_letter(name), letters.put)
    with build() as running, consumer, raw_client(mqtt_dev_broker) as sender:
        harness = running[0]
        assert isinstance(harness, BusHarness)
        service_bus = Bus(settings, service=name, instance=uuid.uuid4().hex[:8], persistent=False)
        for sub in harness.bus._subs:  # the service's own subscriptions, now on a connected bus
            service_bus.subscribe(sub.topic_filter, sub.handler)
        with service_bus:
            assert service_bus.wait_connected(WAIT_S) and consumer.wait_connected(WAIT_S)
            deadline = time.monotonic() + WAIT_S
            got: Delivery | None = None
            while got is None and time.monotonic() < deadline:  # resend until the subscriptions are in place
                sender.publish(topic, payload, qos=1)
                with contextlib.suppress(queue.Empty):
                    got = letters.get(timeout=0.5)
            assert got is not None, f"no dead letter from {name}"
            assert service_bus.stats()["rejected"] >= 1 and service_bus.stats()["handled"] == 0
    letter = got.message
    assert isinstance(letter, DeadLetter)
    assert letter.service == name and letter.topic == topic and letter.payload_size == len(payload) and letter.reason
