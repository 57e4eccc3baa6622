"""Cursor-on-Target of USV obstacles: sea-surface type, position, box size, and uids stable across reports."""

from __future__ import annotations

from datetime import timedelta

import pytest

from services.events.config import EventsSettings
from services.events.cot import to_xml
from services.events.obstacle_ids import ObstacleIds
from services.events.obstacles import obstacle_cots
from shared.contracts.common import GeoPosition
from shared.contracts.examples import EXAMPLES
from shared.contracts.topics import TopicKind
from shared.contracts.usv import Obstacle, ObstacleReport
from tests.unit.events.cot_schema import parse_cot

REPORT = ObstacleReport.model_validate(EXAMPLES[TopicKind.OBSTACLES].model_dump())
SETTINGS = EventsSettings(obstacle_stale_s=6)
M_PER_DEG_LAT = 111_000.0


def _moved(obstacle: Obstacle, north_m: float, oid: str) -> Obstacle:
    p = obstacle.position
    return obstacle.model_copy(
        update={
            "obstacle_id": oid,
            "position": GeoPosition(lat=p.lat + north_m / M_PER_DEG_LAT, lon=p.lon, alt_m=p.alt_m),
        }
    )


def test_obstacle_is_a_sea_surface_item_with_its_size_in_the_detail() -> None:
    (item,) = obstacle_cots(REPORT, SETTINGS, ObstacleIds(5.0, 6.0))
    cot = parse_cot(to_xml(item.cot))
    obstacle = REPORT.obstacles[0]
    assert cot.type == "a-u-S" and cot.uid == "INUS-obstacle-harbour-0"
    assert cot.lat == pytest.approx(obstacle.position.lat, abs=1e-7)
    assert cot.lon == pytest.approx(obstacle.position.lon, abs=1e-7)
    assert cot.start == REPORT.capture_time and cot.stale - cot.start == timedelta(seconds=6)
    size = cot.detail("__obstacle")
    assert size is not None
    assert float(size.get("length", "0")) == pytest.approx(6.2) and float(size.get("width", "0")) == pytest.approx(2.3)
    assert float(size.get("height", "0")) == pytest.approx(1.5) and float(size.get("heading", "0")) == 120.0
    assert size.get("seen_by") == "usv1,usv2" and size.get("source_id") == "o5"
    assert "6.2 x 2.3 x 1.5 m" in (cot.root.findtext("detail/remarks") or "")


def test_nearby_obstacles_keep_their_uid_from_report_to_report() -> None:
    ids = ObstacleIds(gate_m=5.0, forget_s=10.0)
    base = REPORT.obstacles[0]
    first = [base, _moved(base, 40.0, "b")]
    assert ids.assign("harbour", REPORT.capture_time, first) == [0, 1]
    later = REPORT.capture_time + timedelta(seconds=1)
    second = [_moved(base, 41.5, "c"), _moved(base, 1.0, "d"), _moved(base, 200.0, "e")]
    assert ids.assign("harbour", later, second) == [1, 0, 2], "nearest within the gate, a far one is new"
    assert ids.assign("other", later, [base]) == [0], "groups are numbered on their own"
    much_later = later + timedelta(seconds=30)
    assert ids.assign("harbour", much_later, [base]) == [3], "forgotten after forget_s"


def test_two_obstacles_never_share_one_previous_uid() -> None:
    ids = ObstacleIds(gate_m=5.0, forget_s=10.0)
    base = REPORT.obstacles[0]
    ids.assign("h", REPORT.capture_time, [base])
    got = ids.assign("h", REPORT.capture_time, [_moved(base, 2.0, "x"), _moved(base, 0.5, "y")])
    assert got == [1, 0]
