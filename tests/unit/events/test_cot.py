"""Cursor-on-Target XML of object events: well formed, type codes per class, ce/le, stale times, motion, video."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest

from services.events.codes import OBJECT_FUNCTIONS
from services.events.config import EventsSettings, Source
from services.events.cot import UNKNOWN, Cot, Motion, cot_time, course_speed, course_text, to_xml
from services.events.objects import event_cot
from shared.contracts.common import AltitudeReference, ObjectClass
from shared.contracts.events import EventPhase, ObjectEvent
from shared.contracts.examples import EXAMPLES
from shared.contracts.topics import TopicKind
from shared.settings.endpoints import check_tak_url
from tests.unit.events.cot_schema import parse_cot

EVENT = ObjectEvent.model_validate(EXAMPLES[TopicKind.OBJECT_EVENTS].model_dump())
SETTINGS = EventsSettings(stale_s=30)
VIDEO = "http://video.example:8889/whep/uav1/rgb"


def test_running_event_is_a_well_formed_cot_event() -> None:
    cot = parse_cot(to_xml(event_cot(EVENT, SETTINGS, VIDEO).cot))
    assert cot.root.get("how") == "m-g"
    assert cot.uid == f"INUS-{EVENT.event_id}" and cot.type == "a-u-G-U-C-I"
    assert cot.start == EVENT.last_seen and cot.stale - cot.start == timedelta(seconds=30)
    assert cot.time == EVENT.timestamp
    assert cot.lat == pytest.approx(EVENT.position.lat, abs=1e-7)
    assert cot.lon == pytest.approx(EVENT.position.lon, abs=1e-7)
    assert cot.hae == pytest.approx(EVENT.position.alt_m, abs=0.05)
    assert cot.ce == pytest.approx(EVENT.ce90_m, abs=0.05) and cot.le == pytest.approx(EVENT.le90_m, abs=0.05)
    assert cot.speed == pytest.approx(1.4) and cot.course == pytest.approx(212.0)
    assert cot.video_url == VIDEO and cot.callsign == "person uav1.rgb.tq3k8w1f2a-m17"


@pytest.mark.parametrize("label", list(ObjectClass))
def test_type_code_per_class_with_unknown_affiliation_by_default(label: ObjectClass) -> None:
    cot = parse_cot(to_xml(event_cot(EVENT.model_copy(update={"label": label}), SETTINGS, None).cot))
    assert cot.type == f"a-u-{OBJECT_FUNCTIONS[label]}"
    hostile = EventsSettings(affiliation="h")
    assert parse_cot(to_xml(event_cot(EVENT, hostile, None).cot)).type == "a-h-G-U-C-I"


def test_ended_event_is_stale_at_once_forced_and_motion_is_optional() -> None:
    ended = EVENT.model_copy(update={"phase": EventPhase.END, "speed_mps": None, "heading_deg": None})
    item = event_cot(ended, SETTINGS, None)
    cot = parse_cot(to_xml(item.cot))
    assert item.force and cot.stale == cot.start
    assert cot.speed is None and cot.detail("track") is None and cot.detail("__video") is None
    assert not event_cot(EVENT, SETTINGS, None).force


def test_height_is_unknown_unless_above_the_ellipsoid() -> None:
    msl = EVENT.model_copy(update={"position": EVENT.position.model_copy(update={"alt_ref": AltitudeReference.MSL})})
    point = parse_cot(to_xml(event_cot(msl, SETTINGS, None).cot)).root.find("point")
    assert point is not None and point.get("hae") == UNKNOWN


def test_stale_is_never_before_start_and_times_are_utc_milliseconds() -> None:
    t = datetime(2026, 1, 2, 3, 4, 5, 678_900, tzinfo=UTC)
    assert cot_time(t) == "2026-01-02T03:04:05.678Z"
    cot = Cot("u", "a-u-G", "m-g", t, t, t - timedelta(seconds=5), 1.0, 2.0, None, None, None, "c", "r")
    parsed = parse_cot(to_xml(cot))
    assert parsed.stale == parsed.start and parsed.ce == float(UNKNOWN)


@pytest.mark.parametrize(
    ("north", "east", "course", "speed"), [(1, 0, 0, 1), (0, 2, 90, 2), (-3, 0, 180, 3), (-1, -1, 225, 2**0.5)]
)
def test_course_over_ground_from_a_velocity(north: float, east: float, course: float, speed: float) -> None:
    got_course, got_speed = course_speed(north, east)
    assert got_course == pytest.approx(course) and got_speed == pytest.approx(speed)


@pytest.mark.parametrize(
    ("course", "text"),
    [(359.96, "0.0"), (360.0, "0.0"), (-1e-9, "0.0"), (-0.04, "0.0"), (359.94, "359.9"), (-90, "270.0")],
)
def test_course_stays_below_360_after_rounding(course: float, text: str) -> None:
    assert course_text(course) == text
    t = datetime(2026, 1, 1, tzinfo=UTC)
    cot = Cot("u", "a-u-G", "m-g", t, t, t, 1.0, 2.0, None, None, None, "c", "r", motion=Motion(course, 1.0))
    assert parse_cot(to_xml(cot)).course == float(text)  # the schema check refuses a course outside [0, 360)
    due_north, _ = course_speed(1.0, -1e-17)  # atan2 a hair below 0, whose float modulo is 360.0
    assert 0 <= due_north < 360 and course_text(due_north) == "0.0"


def test_settings_refuse_other_schemes_and_parse_sources() -> None:
    assert EventsSettings(tak_url="tcp://127.0.0.1:8087").tak_url.startswith("tcp")
    with pytest.raises(ValueError, match="tak_url"):
        EventsSettings(tak_url="http://127.0.0.1:8087")
    with pytest.raises(ValueError, match="tak_url"):
        check_tak_url("udp://host-without-port")
    assert EventsSettings(sources="events, assets").sources == [Source.EVENTS, Source.ASSETS]
    assert EventsSettings().sources == list(Source)
    assert EventsSettings(video_base_url="https://tak.example/").video_base_url == "https://tak.example"
    with pytest.raises(ValueError):
        EventsSettings(sources="events,radar")
    with pytest.raises(ValueError):
        EventsSettings(affiliation="x")
