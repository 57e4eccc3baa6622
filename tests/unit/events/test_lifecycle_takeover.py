"""A durable lifecycle: every changed event stored with its whole state, taken over by another instance as if
that instance had seen every fix itself, and fixes delivered again not counted twice."""

from __future__ import annotations

import json

from services.backend.lifecycle.engine import Lifecycle, LifecycleSettings, Outcome
from shared.contracts.assets import AssetKind, AssetStatus, Availability, CameraInfo, StreamState
from shared.contracts.events import AlertKind, EventPhase
from shared.contracts.localization import LocalizedObject
from shared.contracts.recordings import RecordingState
from tests.unit.events.test_lifecycle import Clock, fix, zone

INSIDE = 23.6420


def fixes(indexes: range, **kw: object) -> list[LocalizedObject]:
    return [fix(i, **kw) for i in indexes]  # type: ignore[arg-type]


def run(life: Lifecycle, clock: Clock, fixes: list[LocalizedObject]) -> list[Outcome]:
    out = []
    for one in fixes:
        clock.now += 0.2
        life.observe(one)
        taken = life.take()
        life.committed(taken)
        out.append(taken)
    return out


def lifecycle(clock: Clock, *, durable: bool = True) -> Lifecycle:
    return Lifecycle(LifecycleSettings(durable=durable, update_interval_s=1.0), lambda: [zone()], clock)


def test_every_change_is_stored_with_its_state_but_published_at_most_once_a_second() -> None:
    clock = Clock()
    outcomes = run(lifecycle(clock), clock, fixes(range(10)))
    assert all(o.stored and o.saved for o in outcomes), "each fix's batch stores the event and its state"
    published = sum(len(o.published) for o in outcomes)
    assert 2 <= published <= 3, published  # new, then one update a second over 1.8 s
    saved = outcomes[-1].saved[next(iter(outcomes[-1].saved))]
    assert saved["fixes"] == 10 and len(saved["recent"]) == 10
    json.dumps(saved)  # JSON types only: both database servers read it back alike


def test_not_durable_stores_only_what_it_publishes() -> None:
    clock = Clock()
    outcomes = run(lifecycle(clock, durable=False), clock, fixes(range(10)))
    assert all(set(o.stored) == {e.event_id for e in o.published} and not o.saved for o in outcomes)


def test_a_takeover_goes_on_as_if_one_instance_had_seen_every_fix() -> None:
    one_clock, first_clock, second_clock = Clock(), Clock(), Clock()
    stream = fixes(range(20), lon=INSIDE)
    whole = run(lifecycle(one_clock), one_clock, stream)
    first = lifecycle(first_clock)
    before = run(first, first_clock, stream[:12])
    saved = {eid: doc for o in before for eid, doc in o.saved.items()}
    second = lifecycle(second_clock)
    assert second.resume(json.loads(json.dumps(list(saved.values()))), {}) == 1
    after = run(second, second_clock, stream[8:])  # 8..11 again: delivered again, not counted
    assert second.repeated == 4
    last_one = whole[-1].stored[next(iter(whole[-1].stored))]
    last_two = after[-1].stored[next(iter(after[-1].stored))]
    volatile = {"id", "phase", "timestamp"}
    assert last_two.model_dump(exclude=volatile) == last_one.model_dump(exclude=volatile)
    entries = [a for o in before + after for a in o.alerts if a.kind is AlertKind.ZONE_ENTRY]
    assert len(entries) == 1, "the stay's entry was alerted before the takeover, and not again after it"
    assert [a.id for a in entries] == [a.id for o in whole for a in o.alerts if a.kind is AlertKind.ZONE_ENTRY]


def test_forget_drops_only_the_assets_given_away_and_an_end_drops_the_state() -> None:
    clock = Clock()
    life = lifecycle(clock)
    run(life, clock, fixes(range(3)))
    assert life.forget(lambda asset: asset == "cam9") == 0 and len(life.active) == 1
    clock.now += 60
    life.expire()
    ended = life.take()
    assert [m.phase for m in ended.stored.values()] == [EventPhase.END] and not ended.saved
    run(life, clock, fixes(range(100, 101)))
    assert life.forget(lambda asset: asset == "uav1") == 1 and not life.active


def status(stream: StreamState, recording: RecordingState, state: Availability = Availability.ONLINE) -> AssetStatus:
    camera = CameraInfo(camera="rgb", width=640, height=480, stream=stream, recording=recording)
    return AssetStatus(asset="uav1", kind=AssetKind.UAV, state=state, cameras=[camera])


def test_asset_states_pass_to_the_next_holder_in_the_order_the_statuses_came() -> None:
    clock = Clock()
    first = lifecycle(clock)
    first.asset_status(status(StreamState.OK, RecordingState.RECORDING))
    saved = first.take().asset_states
    assert saved == {"uav1": {"state": "online", "streams": {"rgb": "ok"}, "recordings": {"rgb": "recording"}}}
    assert not first.take().asset_states, "stored once per change"
    second = lifecycle(clock)
    second.resume([], json.loads(json.dumps(saved)))
    second.asset_status(status(StreamState.STALLED, RecordingState.DISK_LOW, Availability.OFFLINE))
    kinds = {a.kind for a in second.take().alerts}
    assert kinds == {AlertKind.STREAM_STALLED, AlertKind.RECORDING_STOPPED, AlertKind.ASSET_OFFLINE}, kinds
