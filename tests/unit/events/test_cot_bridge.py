"""The bridge: dispatch by message kind, sources, the per-uid rate limit with a trailing send, TCP retry."""

from __future__ import annotations

import socket
import time
from datetime import UTC, datetime, timedelta

import pytest

from services.events.config import EventsSettings
from services.events.sender import CotSender
from services.events.service import CotBridge
from services.events.throttle import Throttle
from shared.bus import Delivery
from shared.contracts import topics
from shared.contracts.assets import AssetStatus, Availability
from shared.contracts.base import Message
from shared.contracts.events import EventPhase, ObjectEvent
from shared.contracts.examples import EXAMPLES, T0
from shared.contracts.localization import LocalizedObject
from shared.contracts.telemetry import Telemetry
from shared.contracts.topics import TopicKind
from tests.unit.events.cot_schema import parse_cot

NOW = datetime(2026, 6, 1, 13, 0, tzinfo=UTC)


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


class Recorder(CotSender):
    """A sender that keeps what it is given."""

    def __init__(self) -> None:
        super().__init__("udp://127.0.0.1:9")
        self.got: list[bytes] = []

    def send(self, xml: bytes) -> bool:
        self.got.append(xml)
        return True


def delivery(message: Message, topic: str) -> Delivery:
    return Delivery(topic, topics.parse(topic), message, None, False, 0.0)


def example(kind: TopicKind) -> Message:
    return EXAMPLES[kind]


def bridge(clock: Clock, **settings: object) -> tuple[CotBridge, Recorder]:
    sender = Recorder()
    return CotBridge(
        EventsSettings.model_validate(settings), sender, clock=clock, now=lambda: NOW, wall=T0.timestamp
    ), sender


def test_throttle_sends_the_first_holds_the_newest_and_releases_it_after_the_interval() -> None:
    clock = Clock()
    throttle = Throttle(1.0, clock)
    assert throttle.offer("a", b"1") == b"1"
    assert throttle.offer("a", b"2") is None and throttle.offer("a", b"3") is None
    assert throttle.offer("b", b"x") == b"x", "uids are limited on their own"
    clock.t += 0.5
    assert throttle.due() == [] and throttle.held == 1
    clock.t += 0.5
    assert throttle.due() == [b"3"], "only the newest held message, once the interval passed"
    assert throttle.offer("a", b"4") is None, "the released message counts as sent"
    assert throttle.offer("a", b"5", force=True) == b"5"
    clock.t += 2
    assert throttle.due() == [], "a forced message drops the older held one"
    assert throttle.offer("a", b"6") == b"6"
    clock.t += 2
    assert throttle.due() == [] and not throttle._sent, "idle uids are forgotten (memory stays bounded)"


def test_zero_interval_sends_everything() -> None:
    throttle = Throttle(0.0, Clock())
    assert [throttle.offer("a", bytes([i])) for i in range(3)] == [b"\x00", b"\x01", b"\x02"]
    assert not throttle._sent and throttle.due() == [], "nothing is remembered without a limit"


def test_per_frame_fixes_are_limited_per_uid_and_the_last_one_follows() -> None:
    clock = Clock()
    cot, sender = bridge(clock, min_interval_s=1.0)
    fix = example(TopicKind.LOCALIZED)
    assert isinstance(fix, LocalizedObject)
    topic = topics.localized(fix.asset, fix.camera)
    for i in range(10):  # two seconds of fixes at 5 frames/s
        moved = fix.model_copy(
            update={"position": fix.position.model_copy(update={"lon": fix.position.lon + i * 1e-5})}
        )
        cot.handle(delivery(moved, topic))
        clock.t += 0.2
        cot.flush()
    assert len(sender.got) == 3, "at 100 s, then the held newest at 101 s and 102 s: ten fixes, three messages"
    last = parse_cot(sender.got[-1])
    assert last.lon == pytest.approx(fix.position.lon + 9e-5, abs=1e-7), "the newest fix is the one TAK keeps"
    clock.t += 5.0
    cot.flush()
    assert len(sender.got) == 3, "nothing held twice"
    untracked = fix.model_copy(update={"object_id": "abc:0", "tracked": False})
    cot.handle(delivery(untracked, topic))
    assert len(sender.got) == 3, "an untracked detection's fix is not a track"


def test_each_kind_is_dispatched_and_sources_select_what_goes_out() -> None:
    cot, sender = bridge(Clock(), min_interval_s=0)
    status, sample = example(TopicKind.ASSET_STATUS), example(TopicKind.TELEMETRY)
    assert isinstance(status, AssetStatus) and isinstance(sample, Telemetry)
    cot.handle(delivery(sample, topics.telemetry(sample.asset)))
    cot.handle(delivery(status, topics.asset_status(status.asset)))
    cot.handle(delivery(example(TopicKind.OBJECT_EVENTS), topics.object_events("uav1", "rgb")))
    cot.handle(delivery(example(TopicKind.OBSTACLES), topics.obstacles("harbour")))
    cot.handle(delivery(example(TopicKind.LOCALIZED), topics.localized("uav1", "rgb")))
    uids = [parse_cot(x).uid for x in sender.got]
    assert [u.split("-")[1] for u in uids] == ["asset", "5f0c2a9e41d84b7c9a3e2d1f6b8c7a90", "obstacle", "track"]
    only, sent = bridge(Clock(), min_interval_s=0, sources="obstacles")
    only.handle(delivery(example(TopicKind.OBJECT_EVENTS), topics.object_events("uav1", "rgb")))
    only.handle(delivery(status, topics.asset_status(status.asset)))
    only.handle(delivery(example(TopicKind.OBSTACLES), topics.obstacles("harbour")))
    assert [parse_cot(x).type for x in sent.got] == ["a-u-S"]


def test_state_changes_and_ended_events_pass_the_rate_limit() -> None:
    cot, sender = bridge(Clock(), min_interval_s=60)
    status, sample = example(TopicKind.ASSET_STATUS), example(TopicKind.TELEMETRY)
    event = example(TopicKind.OBJECT_EVENTS)
    assert isinstance(status, AssetStatus) and isinstance(event, ObjectEvent)
    cot.handle(delivery(sample, topics.telemetry("uav1")))
    cot.handle(delivery(status, topics.asset_status("uav1")))
    cot.handle(delivery(status.model_copy(update={"state": Availability.OFFLINE}), topics.asset_status("uav1")))
    cot.handle(delivery(event, topics.object_events("uav1", "rgb")))
    cot.handle(delivery(event.model_copy(update={"phase": EventPhase.END}), topics.object_events("uav1", "rgb")))
    stale = [parse_cot(x) for x in sender.got]
    assert len(stale) == 4
    assert stale[1].stale == stale[1].start == NOW, "offline: stale at once"
    assert stale[3].stale == stale[3].start, "ended: stale at once"


def test_the_video_link_follows_the_reported_whep_url_or_the_base_url() -> None:
    status = example(TopicKind.ASSET_STATUS)
    assert isinstance(status, AssetStatus)
    cams = [status.cameras[0].model_copy(update={"whep_url": "http://ingest:8889/whep/uav1/rgb"})]
    cot, sender = bridge(Clock(), min_interval_s=0)
    cot.handle(delivery(status.model_copy(update={"cameras": cams}), topics.asset_status("uav1")))
    cot.handle(delivery(example(TopicKind.LOCALIZED), topics.localized("uav1", "rgb")))
    assert parse_cot(sender.got[-1]).video_url == "http://ingest:8889/whep/uav1/rgb"
    based, sent = bridge(Clock(), min_interval_s=0, video_base_url="https://inus.example")
    based.handle(delivery(example(TopicKind.OBJECT_EVENTS), topics.object_events("uav1", "rgb")))
    assert parse_cot(sent.got[-1]).video_url == "https://inus.example/whep/uav1/rgb"


def test_a_failed_tcp_connection_is_retried_only_after_retry_s() -> None:
    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()  # nothing listens there now
    clock = Clock()
    sender = CotSender(f"tcp://127.0.0.1:{port}", retry_s=2.0, clock=clock)
    opened: list[float] = []
    real_open = sender._open

    def counting_open() -> socket.socket:
        opened.append(clock.t)
        return real_open()

    sender._open = counting_open  # type: ignore[method-assign]
    assert not sender.send(b"<event/>")
    clock.t += 1.0
    assert not sender.send(b"<event/>") and opened == [100.0], "within retry_s: no new connection attempt"
    clock.t += 1.5
    assert not sender.send(b"<event/>") and len(opened) == 2
    sender.close()


def test_the_flusher_thread_sends_held_messages_by_itself() -> None:
    cot, sender = bridge(Clock(), min_interval_s=0.2)
    cot.throttle = Throttle(0.2)  # real time for the thread
    fix = example(TopicKind.LOCALIZED)
    assert isinstance(fix, LocalizedObject)
    cot.start()
    try:
        cot.handle(delivery(fix, topics.localized("uav1", "rgb")))
        later = fix.model_copy(update={"capture_time": fix.capture_time + timedelta(seconds=0.2)})
        cot.handle(delivery(later, topics.localized("uav1", "rgb")))
        assert len(sender.got) == 1
        deadline = time.monotonic() + 3
        while len(sender.got) < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
    finally:
        cot.stop()
    assert len(sender.got) == 2 and parse_cot(sender.got[1]).start == later.capture_time
