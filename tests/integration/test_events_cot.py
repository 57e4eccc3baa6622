"""Cursor-on-Target: object events on a real broker reach a local TAK listener (UDP and TCP) as valid CoT."""

from __future__ import annotations

import queue
import socket
import threading
import time
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta

import pytest

from services.backend.lifecycle.engine import Lifecycle, LifecycleSettings
from services.events.config import EventsSettings
from services.events.sender import CotSender
from services.events.service import SERVICE, CotBridge, subscribe
from shared.bus import Bus, BusSettings
from shared.contracts import topics
from shared.contracts.common import BBox, GeoPosition, ObjectClass, UtmPosition
from shared.contracts.events import ObjectEvent
from shared.contracts.localization import FixSource, LocalizedObject, Uncertainty
from tests.fixtures.mosquitto import DevBroker

T0 = datetime(2026, 3, 1, 10, 0, 0, tzinfo=UTC)


class Listener:
    """A TAK-like receiver on loopback: parses and validates every message it gets."""

    def __init__(self, scheme: str) -> None:
        self.scheme = scheme
        kind = socket.SOCK_DGRAM if scheme == "udp" else socket.SOCK_STREAM
        self.sock = socket.socket(socket.AF_INET, kind)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.events: queue.Queue[ET.Element] = queue.Queue()
        self.invalid: list[bytes] = []
        if scheme == "tcp":
            self.sock.listen(1)
        threading.Thread(target=self._run, daemon=True).start()

    def _parse(self, data: bytes) -> None:
        try:
            root = ET.fromstring(data)
        except ET.ParseError:
            self.invalid.append(data)
            return
        ok = root.tag == "event" and root.find("point") is not None and all(
            root.get(a) for a in ("version", "uid", "type", "time", "start", "stale", "how")
        )  # fmt: skip
        if ok:
            self.events.put(root)
        else:
            self.invalid.append(data)

    def _run(self) -> None:
        try:
            if self.scheme == "udp":
                while True:
                    self._parse(self.sock.recv(65536))
            conn, _ = self.sock.accept()
            pending = b""
            while chunk := conn.recv(65536):
                pending += chunk
                while b"</event>" in pending:
                    head, _, pending = pending.partition(b"</event>")
                    self._parse((head + b"</event>").strip())
        except OSError:
            return


def fixes(n: int) -> list[LocalizedObject]:
    return [
        LocalizedObject(
            source=FixSource.DETECTION, object_id="t5", asset="uav1", camera="rgb", frame_seq=i,
            capture_time=T0 + timedelta(seconds=i * 0.2), label=ObjectClass.VEHICLE, score=0.8,
            box=BBox(x1=1, y1=1, x2=9, y2=9), position=GeoPosition(lat=37.94, lon=23.64 + i * 2e-5, alt_m=31.0),
            utm=UtmPosition(zone=34, hemisphere="N", easting=7e5, northing=4.2e6, epsg=32634),
            uncertainty=Uncertainty(ce90_m=4.2, le90_m=1.1, ellipse_major_m=2, ellipse_minor_m=1,
                                    ellipse_azimuth_deg=0),
        )
        for i in range(n)
    ]  # fmt: skip


@pytest.fixture(params=["udp", "tcp"])
def listener(request: pytest.FixtureRequest) -> Iterator[Listener]:
    lis = Listener(request.param)
    yield lis
    lis.sock.close()


def test_object_events_reach_the_tak_listener_as_valid_cot(mqtt_dev_broker: DevBroker, listener: Listener) -> None:
    settings = EventsSettings(tak_url=f"{listener.scheme}://127.0.0.1:{listener.port}", stale_s=20)
    sender = CotSender(settings.tak_url)
    bridge = CotBridge(settings, sender)
    bus = Bus(BusSettings(url=mqtt_dev_broker.url), service=SERVICE, instance=f"cot-{listener.scheme}")
    publisher = Bus(BusSettings(url=mqtt_dev_broker.url), service="backend", instance="cot", persistent=False)
    subscribe(bridge, bus)
    life = Lifecycle(LifecycleSettings(update_interval_s=0.0), lambda: [])
    sent: list[ObjectEvent] = []
    with bus, publisher:
        assert bus.wait_connected(10) and publisher.wait_connected(10)
        time.sleep(0.3)  # subscription in place
        for f in fixes(10):
            life.observe(f)
            out = life.take()
            life.committed(out)
            for event in out.published:
                publisher.publish(topics.object_events(event.asset, event.camera), event).wait_for_publish(5)
                sent.append(event)
        got = [listener.events.get(timeout=10) for _ in sent]
    sender.close()
    assert not listener.invalid and bridge.failed == 0
    assert len(got) == len(sent) == 10
    assert {g.get("uid") for g in got} == {f"INUS-{sent[0].event_id}"}
    for root, event in zip(got, sent, strict=True):
        point = root.find("point")
        assert point is not None and root.get("type") == "a-u-G-E-V"
        assert float(point.get("lat", "nan")) == pytest.approx(event.position.lat, abs=1e-7)
        assert float(point.get("lon", "nan")) == pytest.approx(event.position.lon, abs=1e-7)
        assert float(point.get("ce", "nan")) == pytest.approx(4.2) and float(point.get("le", "nan")) == pytest.approx(
            1.1
        )
    assert got[-1].find("detail/track") is not None
