"""Object events: fixes grouped per track, trajectory downsampled, ends after a time unseen, alerts once per cause."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

from services.backend.lifecycle.engine import Lifecycle, LifecycleSettings
from services.backend.lifecycle.geometry import in_polygon, valid_ring
from services.backend.lifecycle.rules import ZoneRule
from shared.contracts.assets import AssetKind, AssetStatus, Availability, CameraInfo, StreamState
from shared.contracts.common import BBox, GeoPosition, ObjectClass, UtmPosition
from shared.contracts.events import AlertKind, EventPhase, Severity
from shared.contracts.localization import FixSource, LocalizedObject, Uncertainty
from shared.contracts.recordings import RecordingState

T0 = datetime(2026, 3, 1, 10, 0, 0, tzinfo=UTC)
LAT0, LON0 = 37.9400, 23.6400
SQUARE = [[[23.6410, 37.9390], [23.6430, 37.9390], [23.6430, 37.9410], [23.6410, 37.9410], [23.6410, 37.9390]]]


class Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


def fix(
    i: int,
    *,
    object_id: str = "t1",
    lon: float | None = None,
    label: ObjectClass = ObjectClass.PERSON,
    score: float = 0.5,
    fps: float = 5.0,
    speed: float | None = None,
) -> LocalizedObject:
    t = T0 + timedelta(seconds=i / fps)
    return LocalizedObject(
        source=FixSource.TRACK,
        object_id=object_id,
        asset="uav1",
        camera="rgb",
        frame_seq=i,
        capture_time=t,
        label=label,
        score=score,
        box=BBox(x1=10, y1=10, x2=20, y2=30),
        position=GeoPosition(lat=LAT0, lon=LON0 + i * 1e-5 if lon is None else lon, alt_m=30.0),
        utm=UtmPosition(zone=34, hemisphere="N", easting=700000.0 + i, northing=4200000.0, epsg=32634),
        uncertainty=Uncertainty(
            ce90_m=2.0, le90_m=0.5, ellipse_major_m=1.0, ellipse_minor_m=1.0, ellipse_azimuth_deg=0.0
        ),
        speed_mps=speed,
    )


def zone(**kw: object) -> ZoneRule:
    base: dict[str, object] = dict(
        zone_id="z1",
        name="pier",
        rings=SQUARE,
        classes=frozenset({ObjectClass.PERSON}),
        on_entry=True,
        dwell_s=None,
        max_speed_mps=None,
        severity=Severity.CRITICAL,
    )
    base.update(kw)
    return ZoneRule(**base)  # type: ignore[arg-type]


def lifecycle(zones: list[ZoneRule] | None = None, **kw: float) -> tuple[Lifecycle, Clock]:
    clock = Clock()
    return Lifecycle(LifecycleSettings(**kw), lambda: zones or [], clock), clock  # type: ignore[arg-type]


def test_thirty_seconds_at_five_fps_is_one_event_with_a_downsampled_trajectory() -> None:
    life, clock = lifecycle(trajectory_interval_s=1.0)
    published, stored = [], {}
    for i in range(150):
        label = ObjectClass.VEHICLE if i % 10 == 0 else ObjectClass.PERSON
        life.observe(fix(i, score=0.9 if i == 77 else 0.5, label=label))
        clock.now += 0.2
        out = life.take()
        life.committed(out)
        published += out.published
        stored.update(out.stored)
    clock.now += 5.0
    stored.update(life.take().stored)  # the newest state, held back by the update interval
    events = {m.event_id for m in published}
    assert len(events) == 1
    assert published[0].phase is EventPhase.NEW
    assert all(m.phase is EventPhase.UPDATE for m in published[1:])
    assert 25 <= len(published) <= 35  # rate-limited updates, about one a second, not 150
    assert len(stored) == 1
    last = next(iter(stored.values()))
    assert last.fixes == 150 and last.best_score == 0.9 and last.best_frame_seq == 77
    assert last.label is ObjectClass.PERSON and {v.label: v.votes for v in last.votes}[ObjectClass.VEHICLE] == 15
    assert 29 <= len(last.trajectory) <= 31
    assert last.first_seen == T0 and last.last_seen == T0 + timedelta(seconds=149 / 5)
    assert last.speed_mps is not None and 4.2 < last.speed_mps < 4.6  # 1e-5 deg lon per 0.2 s ~ 4.38 m/s
    assert last.heading_deg is not None and abs(last.heading_deg - 90.0) < 1.0


def test_event_ends_after_the_configured_time_unseen() -> None:
    life, clock = lifecycle(end_after_s=5.0)
    life.observe(fix(0))
    life.committed(life.take())
    clock.now += 4.0
    life.expire()
    assert not life.take().published
    clock.now += 2.0
    life.expire()
    out = life.take()
    assert [m.phase for m in out.published] == [EventPhase.END]
    assert not life.active


def test_a_track_id_seen_again_after_the_gap_is_a_new_event() -> None:
    life, _ = lifecycle(end_after_s=5.0)
    life.observe(fix(0))
    life.observe(fix(100))  # 20 s later in capture time
    out = life.take()
    phases = sorted(m.phase.value for m in out.published)
    assert phases == ["end", "new"] and len({m.event_id for m in out.published}) == 2


def test_walking_into_a_zone_raises_exactly_one_entry_alert() -> None:
    life, _ = lifecycle([zone()])
    alerts = []
    for i in range(300):  # walks east through the zone (lon 23.6400 -> 23.6430)
        life.observe(fix(i))
        alerts += life.take().alerts
    assert [a.kind for a in alerts] == [AlertKind.ZONE_ENTRY]
    assert alerts[0].severity is Severity.CRITICAL and alerts[0].zone_id == "z1"
    assert 23.6410 <= alerts[0].position.lon <= 23.6411  # type: ignore[union-attr]


def test_class_filter_dwell_and_speed() -> None:
    life, _ = lifecycle([zone(classes=frozenset({ObjectClass.VEHICLE}))])
    for i in range(5):
        life.observe(fix(i, lon=23.642))
    assert not life.take().alerts
    life, _ = lifecycle([zone(on_entry=False, dwell_s=10.0, max_speed_mps=3.0)])
    kinds = []
    for i in range(100):
        life.observe(fix(i, lon=23.642, speed=5.0 if i == 80 else 0.5))
        kinds += [a.kind for a in life.take().alerts]
    assert kinds == [AlertKind.LOITERING, AlertKind.SPEEDING]


def test_failed_write_is_retried_and_alert_ids_are_deterministic() -> None:
    life, _ = lifecycle([zone()])
    life.observe(fix(0, lon=23.642))
    first = life.take()
    life.restore(first)
    again = life.take()
    assert [a.id for a in again.alerts] == [a.id for a in first.alerts]
    assert again.published[0].phase is EventPhase.NEW


def test_asset_going_offline_raises_an_alert() -> None:
    life, _ = lifecycle()
    status = dict(asset="uav1", kind=AssetKind.UAV)
    life.asset_status(AssetStatus(**status, state=Availability.OFFLINE))
    assert not life.take().alerts  # never seen online: no transition
    life.asset_status(AssetStatus(**status, state=Availability.ONLINE))
    life.asset_status(AssetStatus(**status, state=Availability.OFFLINE, reason="link lost"))
    alerts = life.take().alerts
    assert [a.kind for a in alerts] == [AlertKind.ASSET_OFFLINE] and "link lost" in alerts[0].message


def test_a_stream_that_stalls_raises_one_alert() -> None:
    life, _ = lifecycle()

    def status(stream: StreamState) -> AssetStatus:
        camera = CameraInfo(camera="rgb", width=640, height=480, stream=stream, detail="no frame for 5 s")
        return AssetStatus(asset="uav1", kind=AssetKind.UAV, state=Availability.ONLINE, cameras=[camera])

    for stream in (StreamState.STARTING, StreamState.OK, StreamState.STALLED, StreamState.STALLED, StreamState.FAILED):
        life.asset_status(status(stream))
    alerts = life.take().alerts
    assert [a.kind for a in alerts] == [AlertKind.STREAM_STALLED]
    assert alerts[0].message == "stream uav1/rgb stalled: no frame for 5 s"


def test_a_recording_that_stops_on_a_low_disk_raises_one_alert() -> None:
    life, _ = lifecycle()

    def status(recording: RecordingState | None, detail: str | None = None) -> AssetStatus:
        camera = CameraInfo(
            camera="rgb", width=640, height=480, stream=StreamState.OK, recording=recording, recording_detail=detail
        )
        return AssetStatus(asset="uav1", kind=AssetKind.UAV, state=Availability.ONLINE, cameras=[camera])

    life.asset_status(status(RecordingState.DISK_LOW, "1% free"))
    assert not life.take().alerts  # the first status seen: no transition
    for state in (RecordingState.RECORDING, RecordingState.PAUSED, RecordingState.DISK_LOW, RecordingState.ERROR):
        life.asset_status(status(state, "1.0% of the disk free" if state is RecordingState.DISK_LOW else None))
    alerts = life.take().alerts
    assert [a.kind for a in alerts] == [AlertKind.RECORDING_STOPPED]
    assert alerts[0].message == "recording of uav1/rgb stopped (disk low): 1.0% of the disk free"


def test_polygon_with_hole_and_ring_validation() -> None:
    hole = [[23.6415, 37.9395], [23.6425, 37.9395], [23.6425, 37.9405], [23.6415, 37.9405], [23.6415, 37.9395]]
    rings = [SQUARE[0], hole]
    assert in_polygon(23.6412, 37.9400, rings)
    assert not in_polygon(23.6420, 37.9400, rings)
    assert not in_polygon(23.6440, 37.9400, rings)
    assert valid_ring(SQUARE[0]) is None
    assert valid_ring(SQUARE[0][:-1]) is not None
    assert valid_ring([[0, 0], [1, 1], [2, 2], [0, 0]]) is not None
