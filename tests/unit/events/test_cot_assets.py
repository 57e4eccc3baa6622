"""Cursor-on-Target of the platform's assets: type per kind, newest position, motion, offline greyed out."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest

from services.events.assets import AssetBook
from services.events.config import EventsSettings
from services.events.cot import Outgoing, to_xml
from services.events.video import VideoLinks
from shared.contracts.assets import AssetKind, AssetStatus, Availability, CameraInfo
from shared.contracts.common import AltitudeReference, GeoPosition
from shared.contracts.examples import EXAMPLES
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.contracts.topics import TopicKind
from tests.unit.events.cot_schema import Parsed, parse_cot

STATUS = AssetStatus.model_validate(EXAMPLES[TopicKind.ASSET_STATUS].model_dump())
SAMPLE = Telemetry.model_validate(EXAMPLES[TopicKind.TELEMETRY].model_dump())
NOW = datetime(2026, 6, 1, 13, 0, tzinfo=UTC)
SETTINGS = EventsSettings(asset_stale_s=45)


def _one(items: list[Outgoing]) -> Parsed:
    assert len(items) == 1
    return parse_cot(to_xml(items[0].cot))


@pytest.mark.parametrize(
    ("kind", "code"),
    [(AssetKind.UAV, "a-u-A-M-F-Q"), (AssetKind.FIXED_CAMERA, "a-u-G-E-S"), (AssetKind.USV, "a-u-S-X")],
)
def test_type_code_per_asset_kind(kind: AssetKind, code: str) -> None:
    book = AssetBook(SETTINGS, lambda: NOW)
    book.on_telemetry(SAMPLE, None)
    assert _one(book.on_status(STATUS.model_copy(update={"kind": kind}), None)).type == code
    friendly = AssetBook(EventsSettings(asset_affiliation="f"), lambda: NOW)
    friendly.on_status(STATUS, None)
    assert _one(friendly.on_telemetry(SAMPLE, None)).type == "a-f-A-M-F-Q"


def test_online_asset_at_its_newest_position_with_course_and_speed() -> None:
    book = AssetBook(SETTINGS, lambda: NOW)
    assert book.on_telemetry(SAMPLE, None) == [], "no status yet: kind unknown"
    first = book.on_status(STATUS, "http://v.example/whep/uav1/rgb")
    assert first[0].force, "a new asset goes out at once"
    cot = parse_cot(to_xml(first[0].cot))
    assert cot.uid == "INUS-asset-uav1" and cot.callsign == "uav1" and cot.root.get("how") == "m-g"
    assert cot.lat == pytest.approx(SAMPLE.position.lat, abs=1e-7) and cot.lon == pytest.approx(SAMPLE.position.lon)
    assert cot.start == SAMPLE.sample_time and cot.stale - cot.start == timedelta(seconds=45)
    assert SAMPLE.velocity is not None
    assert cot.speed == pytest.approx(abs(complex(SAMPLE.velocity.north, SAMPLE.velocity.east)), abs=0.01)
    assert cot.video_url == "http://v.example/whep/uav1/rgb"
    newer = SAMPLE.model_copy(update={"sample_time": SAMPLE.sample_time + timedelta(seconds=1), "velocity": None})
    moved = book.on_telemetry(newer, None)
    assert not moved[0].force and parse_cot(to_xml(moved[0].cot)).speed is None
    assert book.on_telemetry(SAMPLE, None) == [], "an older sample is not sent"


def test_offline_asset_is_stale_at_once_and_sent_when_its_state_changes() -> None:
    book = AssetBook(SETTINGS, lambda: NOW)
    book.on_telemetry(SAMPLE, None)
    book.on_status(STATUS, None)
    again = book.on_status(STATUS, None)
    assert not again[0].force, "same state: rate-limited like telemetry"
    offline = STATUS.model_copy(update={"state": Availability.OFFLINE, "reason": "link lost"})
    item = book.on_status(offline, None)[0]
    cot = parse_cot(to_xml(item.cot))
    assert item.force and cot.start == cot.stale == NOW and cot.speed is None
    assert "link lost" in (cot.root.findtext("detail/remarks") or "")
    assert book.on_telemetry(SAMPLE.model_copy(update={"sample_time": NOW}), None) == [], "offline: stays grey"


def test_height_from_home_altitude_and_simulated_how() -> None:
    position = GeoPosition(lat=1.0, lon=2.0, alt_m=50.0, alt_ref=AltitudeReference.HOME)
    sim = SAMPLE.model_copy(update={"position": position, "home_alt_m": 30.0, "source": TelemetrySource.SIM})
    book = AssetBook(SETTINGS, lambda: NOW)
    book.on_status(STATUS, None)
    cot = _one(book.on_telemetry(sim, None))
    assert cot.hae == pytest.approx(80.0) and cot.root.get("how") == "m-s"


def test_video_links_from_the_base_url_or_the_reported_whep_url() -> None:
    cams = [
        CameraInfo(camera="ir", width=640, height=512),
        CameraInfo(camera="rgb", width=9, height=9, whep_url="http://i:8889/whep/uav1/rgb"),
    ]
    status = STATUS.model_copy(update={"cameras": cams})
    reported = VideoLinks(None)
    reported.learn(status)
    assert reported.url("uav1", "rgb") == "http://i:8889/whep/uav1/rgb" and reported.url("uav1", "ir") is None
    assert reported.of_asset("uav1") == "http://i:8889/whep/uav1/rgb" and reported.of_asset("x") is None
    reported.learn(status.model_copy(update={"cameras": cams[:1]}))
    assert reported.url("uav1", "rgb") is None, "a camera gone from the status loses its link"
    based = VideoLinks("https://inus.example")
    based.learn(status)
    assert based.url("uav1", "ir") == "https://inus.example/whep/uav1/ir" == based.of_asset("uav1")
