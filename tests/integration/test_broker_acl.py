"""Every broker rule of broker/make_acl.py, proven against a real Mosquitto started from broker/mosquitto.conf.

Mosquitto 2 answers an unauthorized QoS 1 publish from an MQTT v5 client with PUBACK reason 0x87 and
drops the message; it grants subscriptions to denied topics but never delivers their messages. A denied
message is proven absent with a barrier: an allowed message published after it on the same connection
reaches the privileged subscriber, so a delivered denied message would have arrived first.
"""

from __future__ import annotations

import ssl
from collections.abc import Callable, Iterator

import pytest

from broker.accounts import Role
from shared.contracts import topics
from shared.contracts.base import new_id
from shared.contracts.examples import COMMAND_EXAMPLES, EXAMPLES
from shared.contracts.topics import CommandKind, Filters, TopicKind
from tests.fixtures.mosquitto import Credentials, SecuredBroker
from tests.fixtures.mqtt import NOT_AUTHORIZED, Probe, accepted

pytestmark = pytest.mark.broker

SUCCESS = 0
GRANTED_QOS1 = 1
Connect = Callable[[Credentials], Probe]


@pytest.fixture
def connect(mqtt_broker: SecuredBroker) -> Iterator[Connect]:
    """Open authenticated probes on the plain listener; all are closed after the test."""
    probes: list[Probe] = []

    def _connect(creds: Credentials) -> Probe:
        probe = Probe(creds.username)
        probes.append(probe)
        reason = probe.connect(mqtt_broker.host, mqtt_broker.port, creds.username, creds.password)
        assert reason.value == SUCCESS, f"{creds.username} refused: {reason}"
        return probe

    yield _connect
    for probe in probes:
        probe.close()


def _refused(broker: SecuredBroker, port: int, username: str | None, password: str | None) -> int:
    probe = Probe("refused")
    try:
        return probe.connect(broker.host, port, username, password).value
    finally:
        probe.close()


def test_anonymous_client_is_refused(mqtt_broker: SecuredBroker) -> None:
    assert _refused(mqtt_broker, mqtt_broker.port, None, None) == NOT_AUTHORIZED


def test_wrong_password_and_unknown_user_are_refused(mqtt_broker: SecuredBroker) -> None:
    backend = mqtt_broker.backend
    assert _refused(mqtt_broker, mqtt_broker.port, backend.username, backend.password + "x") == NOT_AUTHORIZED
    assert _refused(mqtt_broker, mqtt_broker.port, "intruder", backend.password) == NOT_AUTHORIZED


def test_asset_cannot_publish_operator_commands(mqtt_broker: SecuredBroker, connect: Connect) -> None:
    uav = mqtt_broker.assets[0]
    watcher = connect(mqtt_broker.services["tracking"])
    assert watcher.subscribe(Filters.COMMANDS) == GRANTED_QOS1
    assert watcher.subscribe(Filters.TELEMETRY) == GRANTED_QOS1
    asset = connect(uav)
    for kind in CommandKind:
        assert asset.publish(topics.command(uav.username, "cam0", kind)) == NOT_AUTHORIZED
    barrier = topics.telemetry(uav.username)
    assert asset.publish(barrier) == SUCCESS
    assert [m.topic for m in watcher.until(barrier)] == [barrier]


def test_asset_cannot_impersonate_another_asset(mqtt_broker: SecuredBroker, connect: Connect) -> None:
    uav, cam = mqtt_broker.assets[:2]
    asset = connect(uav)
    for topic in (
        topics.telemetry(cam.username),
        topics.asset_status(cam.username),
        topics.frames(cam.username, "cam0"),
        topics.command_ack(cam.username, "cam0"),
        topics.detections(uav.username, "cam0"),
    ):
        assert asset.publish(topic) == NOT_AUTHORIZED, topic


def test_asset_cannot_read_another_assets_frames(mqtt_broker: SecuredBroker, connect: Connect) -> None:
    uav, cam = mqtt_broker.assets[:2]
    spy = connect(cam)
    spy.subscribe(topics.frames(uav.username, "cam0"))
    spy.subscribe(Filters.FRAMES)
    own_command = topics.command(cam.username, "cam0", CommandKind.ZOOM)
    spy.subscribe(own_command)
    detection = connect(mqtt_broker.services["detection"])
    detection.subscribe(Filters.FRAMES)
    frame_topic = topics.frames(uav.username, "cam0")
    assert connect(uav).publish(frame_topic, b"jpeg") == SUCCESS
    assert detection.until(frame_topic)[-1].payload == b"jpeg"
    assert connect(mqtt_broker.backend).publish(own_command) == SUCCESS
    assert [m.topic for m in spy.until(own_command)] == [own_command]


def test_asset_publishes_its_own_data_and_reads_its_own_commands(mqtt_broker: SecuredBroker, connect: Connect) -> None:
    uav = mqtt_broker.assets[0].username
    backend = connect(mqtt_broker.backend)
    backend.subscribe(Filters.ALL)
    asset = connect(mqtt_broker.assets[0])
    assert asset.subscribe(topics.topic_filter(TopicKind.COMMAND, asset=uav, camera="cam0")) == GRANTED_QOS1
    own = [
        topics.asset_status(uav),
        topics.telemetry(uav),
        topics.frames(uav, "cam0"),
        topics.lidar_scans(uav, "lidar0"),
        topics.command_ack(uav, "cam0"),
    ]
    for topic in own:
        assert asset.publish(topic) == SUCCESS, topic
    assert [m.topic for m in backend.until(own[-1])] == own
    command = topics.command(uav, "cam0", CommandKind.POINT)
    assert backend.publish(command) == SUCCESS
    assert asset.until(command)[-1].topic == command


def test_readonly_consumer_cannot_publish(mqtt_broker: SecuredBroker, connect: Connect) -> None:
    backend = connect(mqtt_broker.backend)
    backend.subscribe(Filters.ALL)
    consumer = connect(mqtt_broker.readonly)
    uav = mqtt_broker.assets[0].username
    for topic in (
        topics.command(uav, "cam0", CommandKind.ZOOM),
        topics.telemetry(uav),
        topics.localized(uav, "cam0"),
        topics.service_availability(mqtt_broker.readonly.username, "i1"),
        topics.dead_letter(mqtt_broker.readonly.username),
    ):
        assert consumer.publish(topic) == NOT_AUTHORIZED, topic
    barrier = topics.telemetry(uav)
    assert connect(mqtt_broker.assets[0]).publish(barrier) == SUCCESS
    assert [m.topic for m in backend.until(barrier)] == [barrier]


def test_readonly_consumer_reads_products_but_not_raw_frames_or_scans(
    mqtt_broker: SecuredBroker, connect: Connect
) -> None:
    consumer = connect(mqtt_broker.readonly)
    assert consumer.subscribe(Filters.ALL) == GRANTED_QOS1
    uav = mqtt_broker.assets[0].username
    asset = connect(mqtt_broker.assets[0])
    assert asset.publish(topics.frames(uav, "cam0")) == SUCCESS
    assert asset.publish(topics.lidar_scans(uav, "lidar0")) == SUCCESS
    assert asset.publish(topics.telemetry(uav)) == SUCCESS
    localized = topics.localized(uav, "cam0")
    assert connect(mqtt_broker.services["localization"]).publish(localized) == SUCCESS
    seen = [m.topic for m in consumer.until(localized)]
    assert topics.telemetry(uav) in seen
    assert topics.frames(uav, "cam0") not in seen
    assert topics.lidar_scans(uav, "lidar0") not in seen


def test_bridge_reads_what_it_forwards_and_publishes_only_its_presence(
    mqtt_broker: SecuredBroker, connect: Connect
) -> None:
    bridge = connect(mqtt_broker.users["events"])
    assert bridge.subscribe(Filters.ALL) == GRANTED_QOS1  # granted; each delivery is checked against the read rules
    uav = mqtt_broker.assets[0].username
    asset = connect(mqtt_broker.assets[0])
    assert asset.publish(topics.frames(uav, "cam0")) == SUCCESS
    assert asset.publish(topics.telemetry(uav)) == SUCCESS
    worker = connect(mqtt_broker.services["localization"])
    assert worker.publish(topics.detections(uav, "cam0")) == SUCCESS
    assert worker.publish(topics.obstacles("harbour")) == SUCCESS
    localized = topics.localized(uav, "cam0")
    assert worker.publish(localized) == SUCCESS
    seen = [m.topic for m in bridge.until(localized)]
    assert topics.telemetry(uav) in seen and topics.obstacles("harbour") in seen
    assert topics.frames(uav, "cam0") not in seen and topics.detections(uav, "cam0") not in seen
    for topic in (
        localized,
        topics.telemetry(uav),
        topics.object_events(uav, "cam0"),
        topics.command(uav, "cam0", CommandKind.POINT),
        topics.service_availability("backend", "main"),
        topics.dead_letter("backend"),
    ):
        assert bridge.publish(topic) == NOT_AUTHORIZED, topic
    assert bridge.publish(topics.service_availability("events", "acl")) == SUCCESS
    assert bridge.publish(topics.dead_letter("events")) == SUCCESS


def test_service_does_its_job_over_a_shared_subscription(mqtt_broker: SecuredBroker, connect: Connect) -> None:
    uav = mqtt_broker.assets[0].username
    worker = connect(mqtt_broker.services["detection"])
    assert worker.subscribe(topics.shared("detection", Filters.FRAMES)) == GRANTED_QOS1
    frame = topics.frames(uav, "cam0")
    assert connect(mqtt_broker.assets[0]).publish(frame, b"jpeg") == SUCCESS
    assert worker.until(frame)[-1].payload == b"jpeg"
    products = [
        topics.detections(uav, "cam0"),
        topics.tracks(uav, "cam0"),
        topics.obstacles("harbour"),
        topics.command_ack(uav, "cam0"),
        topics.service_availability("detection", "worker-1"),
        topics.dead_letter("detection"),
    ]
    backend = connect(mqtt_broker.backend)
    backend.subscribe(Filters.ALL)
    for topic in products:
        assert worker.publish(topic) == SUCCESS, topic
    assert [m.topic for m in backend.until(products[-1])] == products


def _forgers(broker: SecuredBroker, sole: str) -> list[Credentials]:
    """Every account of the production configuration but ``sole``, of every role."""
    assert sole in broker.users and {broker.roles[name] for name in broker.users} == set(Role)
    return [creds for name, creds in sorted(broker.users.items()) if name != sole]


def test_only_the_backend_account_publishes_commands(mqtt_broker: SecuredBroker, connect: Connect) -> None:
    """A forged command from any other account is refused and reaches neither the asset nor the tracker."""
    zoom = COMMAND_EXAMPLES[CommandKind.ZOOM]
    asset, camera = zoom.asset, zoom.camera  # type: ignore[attr-defined]
    assert asset in mqtt_broker.users  # the command's asset is an account: it reads its own commands
    readers = [connect(mqtt_broker.users[asset]), connect(mqtt_broker.services["tracking"])]
    for reader in readers:
        assert reader.subscribe(topics.topic_filter(TopicKind.COMMAND, asset=asset, camera=camera)) == GRANTED_QOS1
    for creds in _forgers(mqtt_broker, mqtt_broker.backend.username):
        forger = connect(creds)
        for kind, command in COMMAND_EXAMPLES.items():
            reason = forger.publish(topics.command(asset, camera, kind), command.to_json())
            assert reason == NOT_AUTHORIZED, (creds.username, kind, reason)
    barrier = zoom.model_copy(update={"id": new_id()}).to_json()
    topic = topics.command(asset, camera, CommandKind.ZOOM)
    assert connect(mqtt_broker.backend).publish(topic, barrier) == SUCCESS
    for reader in readers:
        assert [m.payload for m in reader.until(topic)] == [barrier]  # a delivered forgery would have come first


def test_only_the_localization_account_publishes_localized_objects(
    mqtt_broker: SecuredBroker, connect: Connect
) -> None:
    """Forged localized objects (which would become stored objects, alerts and CoT) never reach their readers."""
    example = EXAMPLES[TopicKind.LOCALIZED]
    topic = topics.localized(example.asset, example.camera)  # type: ignore[attr-defined]
    readers = [connect(mqtt_broker.backend), connect(mqtt_broker.users["events"]), connect(mqtt_broker.readonly)]
    for reader in readers:
        assert reader.subscribe(Filters.LOCALIZED) == GRANTED_QOS1
    for creds in _forgers(mqtt_broker, "localization"):
        reason = connect(creds).publish(topic, example.model_copy(update={"id": new_id()}).to_json())
        assert reason == NOT_AUTHORIZED, (creds.username, reason)
    barrier = example.model_copy(update={"id": new_id()}).to_json()
    assert connect(mqtt_broker.services["localization"]).publish(topic, barrier) == SUCCESS
    for reader in readers:
        assert [m.payload for m in reader.until(topic)] == [barrier]


def test_service_cannot_send_commands_or_speak_for_another_service(
    mqtt_broker: SecuredBroker, connect: Connect
) -> None:
    worker = connect(mqtt_broker.services["tracking"])
    uav = mqtt_broker.assets[0].username
    assert worker.publish(topics.command(uav, "cam0", CommandKind.TRACK_START)) == NOT_AUTHORIZED
    assert worker.publish(topics.service_availability("backend", "main")) == NOT_AUTHORIZED
    assert worker.publish(topics.dead_letter("detection")) == NOT_AUTHORIZED


def test_backend_sends_commands_but_not_products(mqtt_broker: SecuredBroker, connect: Connect) -> None:
    backend = connect(mqtt_broker.backend)
    uav = mqtt_broker.assets[0].username
    for kind in CommandKind:
        assert accepted(backend.publish(topics.command(uav, "cam0", kind)))
    availability = topics.service_availability("backend", "main")
    assert accepted(backend.publish(availability, retain=True))
    assert accepted(backend.publish(availability, b"", retain=True))  # clears the retained message
    assert backend.publish(topics.detections(uav, "cam0")) == NOT_AUTHORIZED
    assert backend.publish(topics.telemetry(uav)) == NOT_AUTHORIZED


def test_service_last_will_reaches_the_backend(mqtt_broker: SecuredBroker, connect: Connect) -> None:
    backend = connect(mqtt_broker.backend)
    backend.subscribe(Filters.SERVICE_AVAILABILITY)
    will_topic = topics.service_availability("ingest", "will-test")
    creds = mqtt_broker.services["ingest"]
    dying = Probe("dying")
    assert (
        dying.connect(
            mqtt_broker.host,
            mqtt_broker.port,
            creds.username,
            creds.password,
            will=(will_topic, b"offline"),
            background=False,
        ).value
        == SUCCESS
    )
    sock = dying.client.socket()
    assert sock is not None
    sock.close()  # an unclean loss of the connection fires the will
    assert backend.until(will_topic)[-1].payload == b"offline"
    assert accepted(connect(creds).publish(will_topic, b"", retain=True))  # clears the retained will


def test_health_listener_admits_anonymous_for_uptime_only(mqtt_broker: SecuredBroker) -> None:
    probe = Probe("health")
    try:
        assert probe.connect(mqtt_broker.host, mqtt_broker.health_port).value == SUCCESS
        probe.subscribe("$SYS/broker/uptime")
        assert probe.next_message().topic == "$SYS/broker/uptime"
        assert probe.publish(topics.telemetry(mqtt_broker.assets[0].username)) == NOT_AUTHORIZED
    finally:
        probe.close()


def test_tls_listener_with_self_signed_certificate(mqtt_broker: SecuredBroker) -> None:
    backend = mqtt_broker.backend
    probe = Probe("tls")
    try:
        reason = probe.connect(
            mqtt_broker.host, mqtt_broker.tls_port, backend.username, backend.password, ca_file=mqtt_broker.ca_file
        )
        assert reason.value == SUCCESS
        assert accepted(probe.publish(topics.command(mqtt_broker.assets[0].username, "cam0", CommandKind.ZOOM)))
    finally:
        probe.close()
    anonymous = Probe("tls-anon")
    try:
        assert (
            anonymous.connect(mqtt_broker.host, mqtt_broker.tls_port, ca_file=mqtt_broker.ca_file).value
            == NOT_AUTHORIZED
        )
    finally:
        anonymous.close()
    untrusting = Probe("tls-untrusted")
    with pytest.raises(ssl.SSLCertVerificationError):
        untrusting.connect(
            mqtt_broker.host, mqtt_broker.tls_port, backend.username, backend.password, tls_default_trust=True
        )
