"""The usv_fusion service on a real Mosquitto (production config, users and ACL): scans in, obstacles out."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from datetime import timedelta

import numpy as np
import pytest

from evaluation.usv_fusion.simdata import EPOCH, SimPair, simulate
from services.sim.harbour import HarbourConfig
from services.sim.harbour.config import SceneConfig
from services.usv_fusion.config import FusionSettings
from services.usv_fusion.service import SERVICE, FusionService, subscribe
from shared.bus import Bus, BusSettings, Delivery
from shared.contracts import topics
from shared.contracts.deadletter import DeadLetter
from shared.contracts.topics import Filters
from shared.contracts.usv import ObstacleReport
from tests.fixtures.mosquitto import SecuredBroker

pytestmark = pytest.mark.broker


def _settings(broker: SecuredBroker, user: str) -> BusSettings:
    creds = broker.users[user]
    return BusSettings(url=broker.url, username=creds.username, password=creds.password)


def _wait(predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.02)
    return predicate()


@pytest.fixture(scope="module")
def sim() -> SimPair:
    return simulate(990_700, "calm", 8, config=HarbourConfig(scene=SceneConfig(usv_separation_m=(15.0, 30.0))))


@pytest.fixture
def running(mqtt_broker: SecuredBroker) -> Iterator[tuple[FusionService, Bus, Bus, list[Delivery]]]:
    """The fusion service, a relay publishing scans (the ingest account) and the back end listening."""
    service = FusionService(FusionSettings(groups={"harbour": ("usv_a", "usv_b")}), wall=EPOCH.timestamp)
    fusion = Bus(_settings(mqtt_broker, SERVICE), service=SERVICE, instance="itest", persistent=False)
    publisher = Bus(_settings(mqtt_broker, "ingest"), service="ingest", instance="itest-usv", persistent=False)
    listener = Bus(_settings(mqtt_broker, "backend"), service="backend", instance="itest-usv", persistent=False)
    received: list[Delivery] = []
    lock = threading.Lock()

    def keep(d: Delivery) -> None:
        with lock:
            received.append(d)

    listener.subscribe(Filters.OBSTACLES, keep)
    listener.subscribe(topics.dead_letter(SERVICE), keep)
    subscribe(service, fusion)
    for bus in (fusion, publisher, listener):
        bus.start()
    assert all(bus.wait_connected(10) for bus in (fusion, publisher, listener))  # subscribed
    try:
        yield service, fusion, publisher, received
    finally:
        for bus in (publisher, listener, fusion):
            bus.stop()


def test_two_scans_give_one_obstacle_report(
    running: tuple[FusionService, Bus, Bus, list[Delivery]], sim: SimPair
) -> None:
    service, _, publisher, received = running
    for view in sim.views:
        publisher.publish_scan(view.header, view.points)
    assert _wait(lambda: any(isinstance(d.message, ObstacleReport) for d in received))
    report = next(d.message for d in received if isinstance(d.message, ObstacleReport))
    assert isinstance(report, ObstacleReport)
    assert report.group == "harbour" and report.usvs == ["usv_a", "usv_b"]
    assert report.capture_time == sim.views[0].header.capture_time
    assert len(report.obstacles) >= 3
    lats = np.array([o.position.lat for o in report.obstacles])
    assert np.all(np.abs(lats - 43.2951) < 0.01)  # within a kilometre of the harbour origin
    assert service.counters["reports"] == 1 and service.counters["rejected_scans"] == 0


def test_corrupt_scan_is_refused_and_dead_lettered(
    running: tuple[FusionService, Bus, Bus, list[Delivery]], sim: SimPair
) -> None:
    service, fusion, publisher, received = running
    header = sim.views[0].header.model_copy(
        update={"capture_time": sim.views[0].header.capture_time + timedelta(seconds=5)}
    )
    bad = sim.views[0].points.copy()
    bad[3, 1] = np.nan
    publisher.publish_scan(header, bad)
    assert _wait(lambda: any(isinstance(d.message, DeadLetter) for d in received))
    letter = next(d.message for d in received if isinstance(d.message, DeadLetter))
    assert isinstance(letter, DeadLetter) and "NaN" in letter.reason
    assert service.counters["rejected_scans"] == 1
    for view in sim.views:  # the service goes on
        publisher.publish_scan(view.header, view.points)
    assert _wait(lambda: service.counters["reports"] == 1)
    assert fusion.connected
