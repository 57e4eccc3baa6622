"""The localization service on a real Mosquitto: detections in, localized objects out, ids stable on redelivery,
dead letters, shared subscriptions, and the production broker's ACL for the service's own account."""

from __future__ import annotations

import base64
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pyproj
import pytest

from services.localization.fixes import output_id
from services.localization.service import SERVICE, LocalizationService, subscribe
from shared.bus import Bus, BusSettings
from shared.contracts import topics
from shared.contracts.deadletter import DeadLetter
from shared.contracts.detections import Detections
from tests.fixtures.mosquitto import DevBroker, SecuredBroker
from tests.integration.inbox import Inbox
from tests.unit.localization import loc_builders as b

pytestmark = pytest.mark.broker

WAIT_S = 10.0


class Running:
    """Buses started for one test, stopped afterwards.

    Each test has its own share group: a stopped worker's persistent session keeps its place in its group
    (and its share of the messages) on the session broker until it expires.
    """

    def __init__(self, settings: BusSettings) -> None:
        self.settings = settings
        self.buses: list[Bus] = []
        self.group = f"loc-{uuid.uuid4().hex[:8]}"

    def bus(self, service: str, settings: BusSettings | None = None, **kwargs: object) -> Bus:
        bus = Bus(settings or self.settings, service=service, instance=uuid.uuid4().hex[:12], **kwargs)  # type: ignore[arg-type]
        self.buses.append(bus)
        return bus

    def service(self, folder: Path, settings: BusSettings | None = None) -> LocalizationService:
        bus = self.bus(SERVICE, settings)
        # the builders' frames are captured from T0 on: the staleness budget counts from there
        service = LocalizationService(b.settings(folder, share_group=self.group), bus.publish, wall=b.T0.timestamp)
        subscribe(service, bus)
        bus.start()
        assert bus.wait_connected(WAIT_S), bus.last_error
        return service

    def stop(self) -> None:
        for bus in self.buses:
            bus.stop()


@pytest.fixture
def running(mqtt_dev_broker: DevBroker) -> Iterator[Running]:
    r = Running(BusSettings(url=mqtt_dev_broker.url))
    yield r
    r.stop()


def scene(tmp_path: Path, n: int = 4) -> tuple[np.ndarray, Detections]:
    b.write_calibration(tmp_path)
    p = b.pose()
    truth, pixels = b.visible_ground_points(p, 40)
    return truth[:n], b.detections(b.frame_ref(p), [b.box_at(tuple(px)) for px in pixels[:n]])


def warm_up(sender: Bus, inbox: Inbox, frame_message: Detections) -> None:
    """Publish fresh copies until one is answered: the service's subscriptions are in place."""
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        probe = frame_message.model_copy(update={"id": uuid.uuid4().hex})
        sender.publish(topics.detections("uav1", "rgb"), probe)
        answer = output_id(probe.id, 0)
        if inbox.wait_for(lambda items: any(d.message.id == answer for d in items), 1.0):  # noqa: B023
            return
    raise AssertionError("the localization service never answered")


def client(running: Running, inbox: Inbox, topic_filter: str, settings: BusSettings | None = None) -> Bus:
    bus = running.bus("tester", settings, persistent=False)
    bus.subscribe(topic_filter, inbox)
    bus.start()
    assert bus.wait_connected(WAIT_S), bus.last_error
    return bus


def test_detections_become_localized_objects_with_stable_ids(running: Running, tmp_path: Path) -> None:
    truth, message = scene(tmp_path)
    running.service(tmp_path)
    inbox = Inbox(WAIT_S)
    sender = client(running, inbox, topics.Filters.LOCALIZED)
    warm_up(sender, inbox, message)
    sender.publish(topics.detections("uav1", "rgb"), message)
    ids = [output_id(message.id, i) for i in range(len(truth))]
    assert inbox.wait_for(lambda items: all(any(d.message.id == i for d in items) for i in ids))
    objects = [inbox.with_id(i)[0] for i in ids]
    assert all(d.topic == topics.localized("uav1", "rgb") for d in inbox.items)
    assert b.distances_m(objects, truth).max() < 0.01
    to_utm = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32634", always_xy=True)
    for obj in objects:
        e, n = to_utm.transform(obj.position.lon, obj.position.lat)
        assert obj.utm.epsg == 32634 and abs(obj.utm.easting - e) < 1e-6 and abs(obj.utm.northing - n) < 1e-6
        assert obj.frame_seq == message.frame.seq and obj.capture_time == message.frame.capture_time
    sender.publish(topics.detections("uav1", "rgb"), message)  # redelivered: the same ids come back
    assert inbox.wait_for(lambda items: all(sum(d.message.id == i for d in items) == 2 for i in ids))
    again = [inbox.with_id(i)[1] for i in ids]
    assert [(o.id, o.object_id, o.position) for o in again] == [(o.id, o.object_id, o.position) for o in objects]


def test_a_frame_without_interior_orientation_is_dead_lettered(running: Running, tmp_path: Path) -> None:
    _, message = scene(tmp_path, n=1)
    running.service(tmp_path)
    inbox, letters = Inbox(WAIT_S), Inbox(WAIT_S)
    sender = client(running, inbox, topics.Filters.LOCALIZED)
    client(running, letters, topics.dead_letter(SERVICE))
    warm_up(sender, inbox, message)
    blind = message.model_copy(update={"frame": message.frame.model_copy(update={"calibration": None})})
    sender.publish(topics.detections("uav1", "rgb"), blind)
    assert letters.wait_for(lambda items: len(items) == 1)
    letter = letters.items[0].message
    assert isinstance(letter, DeadLetter) and letter.service == SERVICE
    assert "no interior orientation" in letter.reason
    assert Detections.from_json(base64.b64decode(letter.payload_head_b64)).id == blind.id


def test_workers_of_the_share_group_split_the_inputs(running: Running, tmp_path: Path) -> None:
    _, message = scene(tmp_path, n=1)
    workers = [running.service(tmp_path), running.service(tmp_path)]
    inbox = Inbox(WAIT_S)
    sender = client(running, inbox, topics.Filters.LOCALIZED)
    warm_up(sender, inbox, message)
    time.sleep(0.3)  # the second worker's subscription too
    before = [w.stats().get("received", 0) for w in workers]
    sent = [message.model_copy(update={"id": f"split-{i}"}) for i in range(10)]
    for m in sent:
        sender.publish(topics.detections("uav1", "rgb"), m)
    ids = {output_id(m.id, 0) for m in sent}
    assert inbox.wait_for(lambda items: ids <= {d.message.id for d in items})
    time.sleep(0.2)
    assert sorted(d.message.id for d in inbox.items if d.message.id in ids) == sorted(ids)  # each handled once
    handled = [w.stats()["received"] - n for w, n in zip(workers, before, strict=True)]
    assert sum(handled) == 10 and min(handled) >= 1


def test_the_service_account_may_do_its_work_under_the_production_acl(
    mqtt_broker: SecuredBroker, tmp_path: Path
) -> None:
    def account(name: str) -> BusSettings:
        c = mqtt_broker.users[name]
        return BusSettings(url=mqtt_broker.url, username=c.username, password=c.password)

    running = Running(account("localization"))
    try:
        _, message = scene(tmp_path, n=1)
        running.service(tmp_path)
        inbox = Inbox(WAIT_S)
        reader = client(running, inbox, topics.Filters.LOCALIZED, account(mqtt_broker.backend.username))
        sender = running.bus("detection", account("detection"), persistent=False)
        sender.start()
        assert sender.wait_connected(WAIT_S), sender.last_error
        warm_up(sender, inbox, message)
        assert reader.stats()["received"] >= 1
    finally:
        running.stop()
