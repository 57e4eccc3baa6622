"""The bus library against a real Mosquitto: validation, dead letters, retries, sessions, presence, sharing."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from datetime import UTC, datetime
from pathlib import Path

import paho.mqtt.client as mqtt
import pytest
from paho.mqtt.enums import CallbackAPIVersion

from bench.support.polling import wait_until
from services.stack.servers import find_mosquitto, free_port, port_open
from shared.bus import Bus, BusSettings, Delivery, TransientError
from shared.contracts import topics
from shared.contracts.assets import Availability, ServiceAvailability
from shared.contracts.commands import AckStatus, CommandAck
from shared.contracts.common import Attitude, GeoPosition
from shared.contracts.deadletter import DeadLetter
from shared.contracts.examples import FRAME
from shared.contracts.frames import FrameHeader
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.contracts.topics import TopicKind
from tests.fixtures.mosquitto import DevBroker

pytestmark = pytest.mark.broker

BusFactory = Callable[..., Bus]


def telemetry(asset: str = "uav1", n: int = 0) -> Telemetry:
    return Telemetry(
        asset=asset,
        sample_time=datetime.now(UTC),
        source=TelemetrySource.SIM,
        position=GeoPosition(lat=37.9, lon=23.6, alt_m=100 + n),
        platform=Attitude(yaw_deg=0, pitch_deg=0, roll_deg=0),
    )


class Collector:
    """A handler that records deliveries."""

    def __init__(self) -> None:
        self.items: list[Delivery] = []
        self.lock = threading.Lock()

    def __call__(self, delivery: Delivery) -> None:
        with self.lock:
            self.items.append(delivery)

    def __len__(self) -> int:
        return len(self.items)


@pytest.fixture
def service_bus_settings(mqtt_dev_broker: DevBroker) -> BusSettings:
    """Bus settings on the anonymous development broker (the ACL is tested in test_broker_acl.py)."""
    return BusSettings(url=mqtt_dev_broker.url)


@pytest.fixture
def make_bus(service_bus_settings: BusSettings) -> Iterator[BusFactory]:
    made: list[Bus] = []

    def factory(instance: str, *, start: bool = True, **kwargs: object) -> Bus:
        bus = Bus(service_bus_settings, service=kwargs.pop("service", "tester"), instance=instance, **kwargs)  # type: ignore[arg-type]
        made.append(bus)
        if start:
            bus.start()
            assert bus.wait_connected(10), bus.last_error
        return bus

    yield factory
    for bus in made:
        bus.stop()


def raw_client(settings: BusSettings, name: str) -> mqtt.Client:
    client = mqtt.Client(callback_api_version=CallbackAPIVersion.VERSION2, client_id=name, protocol=mqtt.MQTTv5)
    user, password = settings.credentials()
    client.username_pw_set(user, password)
    connected = threading.Event()
    client.on_connect = lambda *_a: connected.set()
    client.connect(settings.host, settings.port)
    client.loop_start()
    assert connected.wait(10)
    return client


def test_publish_and_receive_a_validated_model(make_bus: BusFactory) -> None:
    got = Collector()
    sub = make_bus("sub1")
    sub.subscribe(topics.Filters.TELEMETRY, got)
    time.sleep(0.2)
    pub = make_bus("pub1", persistent=False)
    sent = telemetry()
    pub.publish(topics.telemetry("uav1"), sent)
    assert wait_until(lambda: len(got) == 1)
    delivery = got.items[0]
    assert delivery.message == sent
    assert delivery.parsed.kind is TopicKind.TELEMETRY and delivery.parsed.asset == "uav1"


def test_publishing_the_wrong_model_or_a_wildcard_is_refused(make_bus: BusFactory) -> None:
    pub = make_bus("pub2", persistent=False)
    with pytest.raises(TypeError):
        pub.publish(topics.detections("uav1", "rgb"), telemetry())
    with pytest.raises(topics.TopicError):
        pub.publish(topics.Filters.TELEMETRY, telemetry())


def test_invalid_payloads_are_counted_dead_lettered_and_the_service_goes_on(
    make_bus: BusFactory, service_bus_settings: BusSettings
) -> None:
    got, letters = Collector(), Collector()
    sub = make_bus("sub3", service="victim")
    sub.subscribe(topics.Filters.TELEMETRY, got)
    watcher = make_bus("watch3")
    watcher.subscribe(topics.dead_letter("victim"), letters)
    time.sleep(0.3)
    raw = raw_client(service_bus_settings, "raw3")
    try:
        extra_field = json.dumps({**json.loads(telemetry().to_json()), "x": 1}).encode()
        for bad in (b"not json", b'{"asset": "uav1"}', extra_field):
            raw.publish(topics.telemetry("uav1"), bad, qos=1).wait_for_publish(5)
        other = telemetry(asset="uav2")  # payload asset contradicts the topic
        raw.publish(topics.telemetry("uav1"), other.to_json(), qos=1).wait_for_publish(5)
        raw.publish(topics.telemetry("uav1"), telemetry().to_json(), qos=1).wait_for_publish(5)
    finally:
        raw.loop_stop()
    assert wait_until(lambda: len(got) == 1 and len(letters) == 4)
    assert sub.stats()["rejected"] == 4
    reasons = [d.message.reason for d in letters.items if isinstance(d.message, DeadLetter)]
    assert any("does not match topic" in r for r in reasons)
    assert any("Extra inputs are not permitted" in r for r in reasons)


def test_a_failing_handler_is_dead_lettered_and_later_messages_still_flow(make_bus: BusFactory) -> None:
    seen: list[float] = []

    def handler(delivery: Delivery) -> None:
        assert isinstance(delivery.message, Telemetry)
        seen.append(delivery.message.position.alt_m)
        if delivery.message.position.alt_m == 100:
            raise RuntimeError("boom")

    sub = make_bus("sub4")
    sub.subscribe(topics.Filters.TELEMETRY, handler)
    time.sleep(0.2)
    pub = make_bus("pub4", persistent=False)
    for n in range(3):
        pub.publish(topics.telemetry("uav1"), telemetry(n=n))
    assert wait_until(lambda: len(seen) == 3)
    assert sub.stats()["handler_errors"] == 1


def test_transient_errors_are_retried_until_the_message_is_handled(make_bus: BusFactory) -> None:
    attempts: list[str] = []

    def flaky(delivery: Delivery) -> None:
        attempts.append(delivery.message.id)
        if len(attempts) < 4:
            raise TransientError("database down")

    sub = make_bus("sub5")
    sub.subscribe(topics.Filters.TELEMETRY, flaky)
    time.sleep(0.2)
    pub = make_bus("pub5", persistent=False)
    sent = telemetry()
    pub.publish(topics.telemetry("uav1"), sent)
    assert wait_until(lambda: len(attempts) >= 4)
    assert set(attempts) == {sent.id}
    assert sub.stats()["retries"] == 3 and sub.stats()["handled"] == 1


def test_a_persistent_consumer_gets_what_was_published_while_it_was_away(make_bus: BusFactory) -> None:
    first = Collector()
    sub = make_bus("durable", start=False)
    sub.subscribe(topics.Filters.TELEMETRY, first)
    sub.start()
    assert sub.wait_connected(10)  # subscribed: the broker keeps the session's subscription from here on
    sub.stop()
    pub = make_bus("pub6", persistent=False)
    sent = [telemetry(n=n) for n in range(5)]
    for message in sent:
        pub.publish(topics.telemetry("uav1"), message).wait_for_publish(5)
    again = Collector()
    back = make_bus("durable", start=False)
    back.subscribe(topics.Filters.TELEMETRY, again)
    back.start()
    assert wait_until(lambda: len(again) == 5)
    assert [d.message.id for d in again.items] == [m.id for m in sent]


def test_batched_acks_leave_for_what_was_handled_even_while_a_later_message_is_retried(
    make_bus: BusFactory,
) -> None:
    """Acknowledgements leave a batch at a time, yet never wait on a message that keeps failing: when the
    connection drops while one is retried, the broker sends again that one and the later ones, never those
    handled before it (an acknowledgement still held at the drop would be lost and its message sent twice)."""
    sent = [telemetry(n=n) for n in range(12)]
    stuck, release, holding, queued = sent[5].id, threading.Event(), threading.Event(), threading.Event()
    handled: list[str] = []

    def handler(delivery: Delivery) -> None:
        if delivery.message.id == sent[0].id:
            holding.set()
            queued.wait(10)  # the other eleven then wait in the lane: the worker takes them as one batch
        if delivery.message.id == stuck and not release.is_set():
            raise TransientError("not now")
        handled.append(delivery.message.id)

    sub = make_bus("batched", start=False)
    sub.subscribe(topics.Filters.TELEMETRY, handler)
    sub.start()
    assert sub.wait_connected(10)
    time.sleep(0.2)
    pub = make_bus("pub14", persistent=False)
    pub.publish(topics.telemetry("uav1"), sent[0])
    assert holding.wait(10)
    for message in sent[1:]:
        pub.publish(topics.telemetry("uav1"), message).wait_for_publish(5)
    assert wait_until(lambda: sub.stats()["queued"] == len(sent) - 1)
    queued.set()
    assert wait_until(lambda: sub.stats()["retries"] >= 3)
    assert handled == [m.id for m in sent[:5]]
    sub._client.socket().shutdown(socket.SHUT_RDWR)  # the connection drops; the bus reconnects to its session
    assert wait_until(lambda: sub.last_error is not None)
    assert wait_until(lambda: sub.connected and sub.last_error is None, timeout=15)
    release.set()
    assert wait_until(lambda: handled.count(stuck) == 2), "retried on the old connection (its ack void), sent again"
    time.sleep(0.3)
    assert [handled.count(m.id) for m in sent[:5]] == [1] * 5


def test_wait_connected_waits_for_the_brokers_suback(tmp_path: Path) -> None:
    """``wait_connected`` means subscribed: with the broker paused (SIGSTOP) after the connection is up, a new
    subscription has no SUBACK and the wait times out; once the broker goes on, it returns true and a message
    published then is delivered."""
    port = free_port()
    conf = tmp_path / "mosquitto.conf"
    conf.write_text(f"listener {port} 127.0.0.1\nallow_anonymous true\n")
    binary = find_mosquitto()
    assert binary is not None, "mosquitto is not installed"
    broker = subprocess.Popen([binary, "-c", str(conf)], stderr=subprocess.DEVNULL)
    settings = BusSettings(url=f"mqtt://127.0.0.1:{port}")
    got = Collector()
    sub = Bus(settings, service="tester", instance="suback", persistent=False)
    pub = Bus(settings, service="tester", instance="suback-pub", persistent=False)
    try:
        assert wait_until(lambda: port_open("127.0.0.1", port), 10)
        sub.start()
        pub.start()
        assert sub.wait_connected(10) and pub.wait_connected(10)
        broker.send_signal(signal.SIGSTOP)
        sub.subscribe(topics.telemetry("suback"), got)
        assert not sub.wait_connected(1.0), "returned before the broker acknowledged the subscription"
        broker.send_signal(signal.SIGCONT)
        assert sub.wait_connected(10)
        pub.publish(topics.telemetry("suback"), telemetry("suback")).wait_for_publish(5)
        assert wait_until(lambda: len(got) == 1, timeout=5)
    finally:
        broker.send_signal(signal.SIGCONT)
        sub.stop()
        pub.stop()
        broker.kill()
        broker.wait(5)


def test_presence_is_retained_and_the_last_will_says_offline(make_bus: BusFactory) -> None:
    states = Collector()
    topic = topics.service_availability("tester", "mortal")
    mortal = make_bus("mortal")
    watcher = make_bus("watch7")
    watcher.subscribe(topic, states)
    assert wait_until(lambda: len(states) >= 1)
    first = states.items[0].message
    assert isinstance(first, ServiceAvailability) and first.state is Availability.ONLINE
    assert states.items[0].retained
    assert not any(d.message.state is Availability.OFFLINE for d in states.items)  # type: ignore[attr-defined]
    mortal._client.socket().close()  # the connection dies without DISCONNECT: the broker sends the will
    assert wait_until(lambda: any(d.message.state is Availability.OFFLINE for d in states.items), 10)  # type: ignore[attr-defined]


def test_shared_subscription_splits_work_without_duplicates(make_bus: BusFactory) -> None:
    a, b = Collector(), Collector()
    for name, got in (("wa", a), ("wb", b)):
        worker = make_bus(name, start=False)
        worker.subscribe(topics.Filters.TELEMETRY, got, share_group="workers")
        worker.start()
        assert worker.wait_connected(10)
    time.sleep(0.3)
    pub = make_bus("pub8", persistent=False)
    sent = [telemetry(n=n) for n in range(200)]
    for message in sent:
        pub.publish(topics.telemetry("uav1"), message)
    assert wait_until(lambda: len(a) + len(b) == 200, 10)
    ids_a = {d.message.id for d in a.items}
    ids_b = {d.message.id for d in b.items}
    assert not ids_a & ids_b and ids_a | ids_b == {m.id for m in sent}
    assert len(a) > 20 and len(b) > 20


def test_a_slow_frame_consumer_drops_and_counts_frames(make_bus: BusFactory) -> None:
    handled: list[int] = []

    def slow(delivery: Delivery) -> None:
        assert isinstance(delivery.message, FrameHeader) and delivery.data == b"\xff\xd8jpeg"
        handled.append(delivery.message.frame.seq)
        time.sleep(0.05)

    sub = make_bus("slowpoke")
    sub.subscribe(topics.Filters.FRAMES, slow)
    time.sleep(0.2)
    pub = make_bus("cam9", persistent=False)
    for seq in range(100):
        header = FrameHeader(frame=FRAME.model_copy(update={"seq": seq}))
        pub.publish_frame(header, b"\xff\xd8jpeg")
    assert wait_until(lambda: sub.stats()["dropped"] + len(handled) == 100, 10)
    stats = sub.stats()
    assert stats["dropped"] > 50 and stats["queued"] <= sub.settings.frame_buffer
    assert handled == sorted(handled) and handled[-1] == 99


def test_size_limit_on_publish_and_on_receive(service_bus_settings: BusSettings) -> None:
    small = service_bus_settings.model_copy(update={"max_payload_bytes": 4096})
    got = Collector()
    sub = Bus(small, service="tester", instance="small")
    sub.subscribe(topics.Filters.TELEMETRY, got)
    sub.start()
    raw = raw_client(service_bus_settings, "raw10")
    try:
        assert sub.wait_connected(10)
        with pytest.raises(ValueError, match="exceeds"):
            sub.publish_frame(FrameHeader(frame=FRAME), b"x" * 5000)
        time.sleep(0.2)
        big = telemetry().model_copy(update={"id": "x" * 128})
        padded = big.to_json().replace(b'"asset"', b" " * 6000 + b'"asset"')
        raw.publish(topics.telemetry("uav1"), padded, qos=1).wait_for_publish(5)
        raw.publish(topics.telemetry("uav1"), telemetry().to_json(), qos=1).wait_for_publish(5)
        assert wait_until(lambda: len(got) == 1)
        time.sleep(0.3)
        assert len(got) == 1 and len(got.items[0].message.to_json()) < 4096
    finally:
        raw.loop_stop()
        sub.stop()


def test_reconnects_and_resubscribes_after_a_broker_restart(tmp_path: Path) -> None:
    port = free_port()
    conf = tmp_path / "mosquitto.conf"
    conf.write_text(f"listener {port} 127.0.0.1\nallow_anonymous true\n")  # no persistence: subscriptions die

    def start_broker() -> subprocess.Popen[bytes]:
        binary = find_mosquitto()
        assert binary is not None, "mosquitto is not installed"
        proc = subprocess.Popen([binary, "-c", str(conf)], stderr=subprocess.DEVNULL)
        assert wait_until(lambda: port_open("127.0.0.1", port), 10)
        return proc

    broker = start_broker()
    settings = BusSettings(url=f"mqtt://127.0.0.1:{port}", reconnect_min_s=1, reconnect_max_s=2)
    got = Collector()
    sub = Bus(settings, service="tester", instance="phoenix")
    sub.subscribe(topics.Filters.TELEMETRY, got)
    sub.start()
    pub = Bus(settings, service="tester", instance="pub11", persistent=False).start()
    try:
        assert sub.wait_connected(10) and pub.wait_connected(10)
        broker.kill()
        broker.wait(5)
        assert wait_until(lambda: not sub.connected, 10)
        broker = start_broker()
        assert wait_until(lambda: sub.connected and pub.connected, 15), sub.last_error
        time.sleep(0.3)
        pub.publish(topics.telemetry("uav1"), telemetry())
        assert wait_until(lambda: len(got) == 1, 10)
    finally:
        pub.stop()
        sub.stop()
        broker.kill()
        broker.wait(5)


def test_an_invalid_command_is_answered_with_a_rejected_ack(
    make_bus: BusFactory, service_bus_settings: BusSettings
) -> None:
    acks = Collector()
    handled = Collector()
    tracker = make_bus("trk12", service="tracking")
    tracker.subscribe(topics.Filters.commands("track_start"), handled)
    watcher = make_bus("watch12")
    watcher.subscribe(topics.Filters.COMMAND_ACKS, acks)
    time.sleep(0.3)
    raw = raw_client(service_bus_settings, "raw12")
    bad = {
        "id": "cmd-42",
        "kind": "track_start",
        "asset": "uav1",
        "camera": "rgb",
        "issued_by": "o",
        "box": {"x1": 50, "y1": 50, "x2": 10, "y2": 60},
    }
    try:
        raw.publish(topics.command("uav1", "rgb", "track_start"), json.dumps(bad).encode(), qos=1).wait_for_publish(5)
    finally:
        raw.loop_stop()
    assert wait_until(lambda: len(acks) == 1)
    ack = acks.items[0].message
    assert isinstance(ack, CommandAck)
    assert (ack.command_id, ack.status, ack.handled_by) == ("cmd-42", AckStatus.REJECTED, "tracking")
    assert "x2 > x1" in (ack.reason or "") and len(handled) == 0


def test_a_deferred_sink_acknowledges_only_when_it_says_so(make_bus: BusFactory) -> None:
    held: list[tuple[Delivery, Callable[[], None]]] = []
    sub = make_bus("deferred", service="store")
    sub.subscribe_deferred(topics.Filters.TELEMETRY, lambda d, ack: held.append((d, ack)))
    time.sleep(0.2)
    pub = make_bus("pub13", persistent=False)
    for n in range(3):
        pub.publish(topics.telemetry("uav1"), telemetry(n=n))
    assert wait_until(lambda: len(held) == 3)
    assert sub.stats()["handled"] == 0
    for _delivery, ack in held:
        ack()
    assert wait_until(lambda: sub.stats()["handled"] == 3)


def test_a_subscription_made_while_the_bus_connects_is_never_lost(service_bus_settings: BusSettings) -> None:
    """``with Bus(...) as bus: bus.subscribe(...)`` (how services start) races the connection's own subscribing:
    each of many starts must still receive what is published after ``wait_connected``."""
    publisher = Bus(service_bus_settings, service="tester", instance="race-pub", persistent=False).start()
    try:
        assert publisher.wait_connected(10), publisher.last_error
        for attempt in range(40):
            got = Collector()
            with Bus(service_bus_settings, service="tester", instance=f"race{attempt}", persistent=False) as bus:
                bus.subscribe(topics.Filters.ASSET_STATUS, got)
                time.sleep((attempt % 10) * 0.0005)  # the next one lands before, during or after the CONNACK
                bus.subscribe(topics.Filters.TELEMETRY, got)
                assert bus.wait_connected(10), bus.last_error
                publisher.publish(topics.telemetry(f"race{attempt}"), telemetry(f"race{attempt}"))
                assert wait_until(lambda got=got: len(got) >= 1, timeout=5), f"start {attempt}: nothing came"
    finally:
        publisher.stop()
