"""Cursor-on-Target of localized track fixes: one uid per track, ce/le from the uncertainty, motion, video."""

from __future__ import annotations

from datetime import timedelta

import pytest

from services.events.config import EventsSettings
from services.events.cot import to_xml
from services.events.tracks import is_tracked, track_cot, track_uid
from shared.contracts.common import ObjectClass
from shared.contracts.examples import EXAMPLES
from shared.contracts.localization import FixSource, LocalizedObject
from shared.contracts.topics import TopicKind
from tests.unit.events.cot_schema import parse_cot

FIX = LocalizedObject.model_validate(EXAMPLES[TopicKind.LOCALIZED].model_dump())
SETTINGS = EventsSettings(track_stale_s=8)


def test_track_fix_is_a_cot_event_at_the_fix_with_its_errors_and_motion() -> None:
    cot = parse_cot(to_xml(track_cot(FIX, SETTINGS, "http://v.example/whep/uav1/rgb").cot))
    assert cot.uid == "INUS-track-uav1-rgb-detection-uav1.rgb.tq3k8w1f2a-m17" and cot.type == "a-u-G-U-C-I"
    assert cot.lat == pytest.approx(FIX.position.lat, abs=1e-7) and cot.lon == pytest.approx(FIX.position.lon, abs=1e-7)
    assert cot.ce == pytest.approx(FIX.uncertainty.ce90_m, abs=0.05)
    assert cot.le == pytest.approx(FIX.uncertainty.le90_m, abs=0.05)
    assert cot.start == FIX.capture_time and cot.stale - cot.start == timedelta(seconds=8)
    assert cot.course == pytest.approx(212.0) and cot.speed == pytest.approx(1.4)
    assert cot.video_url == "http://v.example/whep/uav1/rgb"


def test_uid_is_stable_along_a_track_and_differs_between_tracks_and_sources() -> None:
    later = FIX.model_copy(update={"frame_seq": 2000, "capture_time": FIX.capture_time + timedelta(seconds=3)})
    assert track_uid("X", later) == track_uid("X", FIX)
    assert track_uid("X", FIX.model_copy(update={"object_id": "t18"})) != track_uid("X", FIX)
    assert track_uid("X", FIX.model_copy(update={"source": FixSource.TRACK})) != track_uid("X", FIX)


def test_only_fixes_of_tracks_are_sent() -> None:
    assert is_tracked(FIX)
    assert is_tracked(FIX.model_copy(update={"source": FixSource.TRACK, "object_id": "3f2a", "tracked": False}))
    assert not is_tracked(FIX.model_copy(update={"object_id": "0123456789abcdef0123456789abcdef:4", "tracked": False}))


def test_unknown_motion_sends_no_track_and_the_class_picks_the_type() -> None:
    still = FIX.model_copy(update={"heading_deg": None, "label": ObjectClass.VESSEL})
    cot = parse_cot(to_xml(track_cot(still, SETTINGS, None).cot))
    assert cot.speed is None and cot.type == "a-u-S" and cot.video_url is None
