"""Alert rules: one entry per object, zone and stay, boundary hysteresis, per-rule limits with grouping."""

from __future__ import annotations

import math
import random

import pytest

from services.backend.lifecycle.engine import Lifecycle
from services.backend.lifecycle.geometry import boundary_distance_m
from shared.contracts.events import Alert, AlertKind, EventPhase
from shared.contracts.localization import FixSource, LocalizedObject
from tests.unit.events.test_lifecycle import SQUARE, Clock, fix, lifecycle, zone

WEST = 23.6410
"""The zone's west edge (longitude); it spans latitudes 37.9390 to 37.9410."""
M_LON = 1 / (111_195.0 * math.cos(math.radians(37.94)))
"""Degrees of longitude per metre at the zone."""


def at(i: int, east_m: float, *, object_id: str = "t1", tracked: bool = True) -> LocalizedObject:
    """Fix ``i`` of an object ``east_m`` metres east of the zone's west edge (negative: outside)."""
    f = fix(i, object_id=object_id, lon=WEST + east_m * M_LON)
    return f if tracked else f.model_copy(update={"source": FixSource.DETECTION, "tracked": False})


def run(life: Lifecycle, clock: Clock, fixes: list[LocalizedObject], step_s: float = 0.2) -> list[Alert]:
    alerts: list[Alert] = []
    for f in fixes:
        life.observe(f)
        clock.now += step_s
        life.expire()
        out = life.take()
        life.committed(out)
        alerts += out.alerts
    return alerts


def test_boundary_distance_is_signed_metres() -> None:
    assert boundary_distance_m(WEST + 5 * M_LON, 37.9400, SQUARE) == pytest.approx(5.0, abs=0.05)
    assert boundary_distance_m(WEST - 7 * M_LON, 37.9400, SQUARE) == pytest.approx(-7.0, abs=0.05)
    assert boundary_distance_m(23.6420, 37.9400, SQUARE) == pytest.approx(1e-3 / M_LON, rel=1e-3)  # the middle


@pytest.mark.parametrize(("margin_m", "entries"), [(3.0, range(1, 2)), (0.0, range(20, 300))])
def test_a_walk_along_the_boundary_enters_once_with_hysteresis(margin_m: float, entries: range) -> None:
    rng = random.Random(4)
    life, clock = lifecycle([zone()], hysteresis_m=margin_m)
    walk = [at(i, 1.0 + rng.gauss(0.0, 1.0)) for i in range(300)]  # 1 m inside the edge, 1 m of noise
    raised = [a for a in run(life, clock, walk) if a.kind is AlertKind.ZONE_ENTRY]
    assert len(raised) in entries  # without hysteresis every crossing of the noisy fixes is an entry


def test_one_entry_per_object_and_zone_until_it_leaves() -> None:
    life, clock = lifecycle([zone(), zone(zone_id="z2", name="quay")], hysteresis_m=2.0)
    path = [at(i, m) for i, m in enumerate([-10, 5, 6, 5, -1, 6, 5])]  # -1 m is within the margin: no exit
    path += [at(10 + i, m) for i, m in enumerate([-5, -6, 5])]  # out by 5 m, then in again
    path += [at(20, 5, object_id="t2")]
    alerts = run(life, clock, path)
    entries = [(a.zone_id, a.message.split()[1]) for a in alerts if a.kind is AlertKind.ZONE_ENTRY]
    assert sorted(entries) == sorted([("z1", "t1"), ("z2", "t1")] * 2 + [("z1", "t2"), ("z2", "t2")])
    assert len({a.id for a in alerts}) == len(alerts)


def test_an_object_inside_whose_event_ends_and_begins_again_does_not_enter_again() -> None:
    life, clock = lifecycle([zone()], end_after_s=2.0)
    alerts = run(life, clock, [at(i, 10) for i in range(5)])
    clock.now += 5.0
    life.expire()
    out = life.take()
    assert [m.phase for m in out.published] == [EventPhase.END]
    alerts += run(life, clock, [at(100 + i, 10) for i in range(5)])
    assert [a.kind for a in alerts] == [AlertKind.ZONE_ENTRY]


def test_a_rule_over_its_limit_groups_the_rest_into_one_alert() -> None:
    life, clock = lifecycle([zone()], rule_max_alerts=5, rule_window_s=30.0)
    crowd = [at(i, 10, object_id=f"p{i}") for i in range(40)]  # 40 people enter within 8 s
    alerts = run(life, clock, crowd)
    assert len(alerts) == 5 and all(a.repeats == 0 for a in alerts)
    clock.now += 30.0
    life.expire()
    [group] = life.take().alerts
    assert group.repeats == 35 and group.kind is AlertKind.ZONE_ENTRY and group.zone_id == "z1"
    assert group.message.startswith("35 more zone_entry alerts") and "p39" in group.message
    assert life.limiter.held == 35
    later = run(life, clock, [at(100, 10, object_id="late")])
    assert len(later) == 1 and later[0].repeats == 0  # a new window


def test_a_second_rule_has_its_own_limit() -> None:
    life, clock = lifecycle([zone(), zone(zone_id="z2", name="quay")], rule_max_alerts=1, rule_window_s=60.0)
    alerts = run(life, clock, [at(i, 10, object_id=f"p{i}") for i in range(3)])
    assert sorted(a.zone_id for a in alerts) == ["z1", "z2"]


def test_fixes_of_no_confirmed_track_make_no_object_and_no_alert() -> None:
    life, clock = lifecycle([zone()])
    alerts = run(life, clock, [at(i, 10, object_id=f"msg{i}:0", tracked=False) for i in range(10)])
    assert alerts == [] and not life.active and life.untracked == 10
    assert not life.take().published
