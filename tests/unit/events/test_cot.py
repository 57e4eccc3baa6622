"""Cursor-on-Target XML: well formed, type codes per class, ce/le from CE90/LE90, stale times, motion."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from datetime import datetime, timedelta

import pytest

from services.events.config import EventsSettings
from services.events.cot import TYPES, event_xml
from shared.contracts.common import AltitudeReference, ObjectClass
from shared.contracts.events import EventPhase, ObjectEvent
from shared.contracts.examples import EXAMPLES
from shared.contracts.topics import TopicKind

EVENT = ObjectEvent.model_validate(EXAMPLES[TopicKind.OBJECT_EVENTS].model_dump())


def parse_time(text: str) -> datetime:
    return datetime.fromisoformat(text.replace("Z", "+00:00"))


def test_running_event_is_a_well_formed_cot_event() -> None:
    root = ET.fromstring(event_xml(EVENT, uid_prefix="INUS", stale_s=30))
    assert root.tag == "event" and root.get("version") == "2.0" and root.get("how") == "m-g"
    assert root.get("uid") == f"INUS-{EVENT.event_id}" and root.get("type") == "a-u-G-U-C-I"
    start, stale = parse_time(root.get("start", "")), parse_time(root.get("stale", ""))
    assert start == EVENT.last_seen and stale - start == timedelta(seconds=30)
    point = root.find("point")
    assert point is not None
    assert float(point.get("lat", "nan")) == pytest.approx(EVENT.position.lat, abs=1e-7)
    assert float(point.get("lon", "nan")) == pytest.approx(EVENT.position.lon, abs=1e-7)
    assert float(point.get("ce", "nan")) == pytest.approx(EVENT.ce90_m, abs=0.05)
    assert float(point.get("le", "nan")) == pytest.approx(EVENT.le90_m, abs=0.05)
    track = root.find("detail/track")
    assert track is not None and float(track.get("speed", "0")) == pytest.approx(1.4)
    assert float(track.get("course", "0")) == pytest.approx(212.0)


@pytest.mark.parametrize("label", list(ObjectClass))
def test_type_code_per_class_with_unknown_affiliation(label: ObjectClass) -> None:
    root = ET.fromstring(event_xml(EVENT.model_copy(update={"label": label}), uid_prefix="X", stale_s=5))
    assert root.get("type") == TYPES[label] and root.get("type", "").startswith("a-u-")


def test_ended_event_is_stale_at_once_and_motion_is_optional() -> None:
    ended = EVENT.model_copy(update={"phase": EventPhase.END, "speed_mps": None, "heading_deg": None})
    root = ET.fromstring(event_xml(ended, uid_prefix="INUS", stale_s=30))
    assert root.get("stale") == root.get("start")
    assert root.find("detail/track") is None
    msl = EVENT.model_copy(update={"position": EVENT.position.model_copy(update={"alt_ref": AltitudeReference.MSL})})
    point = ET.fromstring(event_xml(msl, uid_prefix="INUS", stale_s=30)).find("point")
    assert point is not None and point.get("hae") == "9999999.0"  # not a height above the ellipsoid: unknown


def test_settings_refuse_other_schemes() -> None:
    assert EventsSettings(tak_url="tcp://127.0.0.1:8087").tak_url.startswith("tcp")
    with pytest.raises(ValueError, match="tak_url"):
        EventsSettings(tak_url="http://127.0.0.1:8087")
