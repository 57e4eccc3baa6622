"""The staleness budget on a real Mosquitto: a backlog of old detections queued at the broker while localization
was away is dropped, acknowledged (never delivered again) and counted in the service's status; fresh ones pass."""

from __future__ import annotations

import uuid
from datetime import timedelta
from pathlib import Path

import pytest

from services.localization.fixes import output_id
from services.localization.service import SERVICE, LocalizationService, subscribe
from shared.bus import Bus, BusSettings, Delivery
from shared.bus.status import StatusReporter
from shared.contracts import topics
from shared.contracts.assets import ServiceStatus
from shared.contracts.base import utc_now
from shared.contracts.detections import Detections
from tests.fixtures.mosquitto import DevBroker
from tests.integration.inbox import Inbox
from tests.unit.localization import loc_builders as b

pytestmark = pytest.mark.broker

WAIT_S = 15.0
OLD = 20
FRESH = 5


def captured(message: Detections, age_s: float) -> Detections:
    """A copy of ``message`` (new id) captured ``age_s`` ago."""
    frame = message.frame.model_copy(update={"capture_time": utc_now() - timedelta(seconds=age_s)})
    return message.model_copy(update={"id": uuid.uuid4().hex, "frame": frame})


def test_a_backlog_of_old_detections_is_dropped_counted_and_acknowledged(
    mqtt_dev_broker: DevBroker, tmp_path: Path
) -> None:
    b.write_calibration(tmp_path)
    p = b.pose()
    _, pixels = b.visible_ground_points(p, 4)
    base = b.detections(b.frame_ref(p), [b.box_at(tuple(px)) for px in pixels[:2]])
    settings = BusSettings(url=mqtt_dev_broker.url, status_interval_s=0.5)
    group, instance = f"stale-{uuid.uuid4().hex[:8]}", uuid.uuid4().hex[:12]
    loc_settings = b.settings(tmp_path, share_group=group, staleness_budget_s=5.0)

    def worker() -> tuple[Bus, LocalizationService]:
        bus = Bus(settings, service=SERVICE, instance=instance)  # a persistent session: the broker queues for it
        service = LocalizationService(loc_settings, bus.publish)
        subscribe(service, bus)
        bus.start()
        assert bus.wait_connected(WAIT_S), bus.last_error
        return bus, service

    outputs, statuses = Inbox(WAIT_S), Inbox(WAIT_S)
    watcher = Bus(settings, service="tester", instance=uuid.uuid4().hex[:12], persistent=False)
    watcher.subscribe(topics.Filters.LOCALIZED, outputs)
    watcher.subscribe(topics.service_status(SERVICE, instance), statuses)
    with watcher:
        assert watcher.wait_connected(WAIT_S)
        first, _ = worker()
        first.stop()  # away: what is published now waits at the broker in its session
        old = [captured(base, 60.0 + i) for i in range(OLD)]
        for message in old:
            watcher.publish(topics.detections("uav1", "rgb"), message)

        bus, service = worker()
        with StatusReporter(bus, service.staleness):
            fresh = [captured(base, 0.0) for _ in range(FRESH)]
            for message in fresh:
                watcher.publish(topics.detections("uav1", "rgb"), message)
            wanted = {output_id(m.id, i) for m in fresh for i in range(2)}
            assert outputs.wait_for(lambda items: wanted <= {d.message.id for d in items}), "fresh ones pass"

            def counted(items: list[Delivery]) -> bool:
                last = items[-1].message if items else None
                return isinstance(last, ServiceStatus) and last.dropped_stale == OLD and last.processed == FRESH

            assert statuses.wait_for(counted), [d.message for d in statuses.items[-1:]]
        bus.stop()
        assert service.counters["dropped_stale"] == OLD
        dropped_ids = {output_id(m.id, i) for m in old for i in range(2)}
        assert not dropped_ids & {d.message.id for d in outputs.items}, "no stale detection was localized"
        status = statuses.items[-1].message
        assert isinstance(status, ServiceStatus) and status.lag_s is not None and status.lag_s < 5.0

        again, service = worker()  # the backlog was acknowledged: the broker has nothing left for the session
        try:
            probe = captured(base, 0.0)
            watcher.publish(topics.detections("uav1", "rgb"), probe)
            assert outputs.wait_for(lambda items: output_id(probe.id, 0) in {d.message.id for d in items})
            assert service.counters["dropped_stale"] == 0 and service.counters["received"] == 1
        finally:
            again.stop()
