"""The readers' fast paths give what the plain ones give: samples, and the same problems for refused values."""

from __future__ import annotations

import gc
import math
from typing import Any

import pytest
from pydantic import ValidationError

from shared.contracts.common import AltitudeReference
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.protocols import read_telemetry_bytes
from shared.protocols.gc_pause import gc_paused
from shared.protocols.sample import PROBE_ROWS, sample_id, validate_samples, validation_detail
from shared.protocols.st0601 import MAPPINGS, _read_items, build_packet, decode_values, packet_span
from tests.unit.protocols.proto_builders import T0, T0_US


def _row(i: int, zoom: float = 2.0) -> dict[str, Any]:
    """Sample fields as a reader makes them: a moving position, a camera and a gimbal held still."""
    return {
        "id": sample_id("uav1", TelemetrySource.KLV, T0),
        "asset": "uav1",
        "sample_time": T0,
        "timestamp": T0,
        "source": TelemetrySource.KLV,
        "position": {"lat": 45.0 + i * 1e-5, "lon": 7.0, "alt_m": 300.0, "alt_ref": AltitudeReference.MSL},
        "gimbal": {"yaw_deg": 10.0, "pitch_deg": -45.0, "roll_deg": 0.0},
        "camera": {"zoom": zoom, "hfov_deg": 48.0},
    }


def _one_by_one(rows: list[dict[str, Any]]) -> tuple[list[Telemetry], list[str]]:
    samples, problems = [], []
    for row in rows:
        try:
            samples.append(Telemetry.model_validate(row))
        except ValidationError as exc:
            problems.append(f"values out of range: {validation_detail(exc)}")
    return samples, problems


def test_shared_nested_models_give_the_samples_built_one_by_one() -> None:
    count = 3 * PROBE_ROWS
    samples, problems = validate_samples([_row(i) for i in range(count)], [(i, None) for i in range(count)], "klv")
    want, _ = _one_by_one([_row(i) for i in range(count)])
    assert problems == []
    assert samples == want
    assert samples[0].camera is samples[-1].camera  # built once
    assert samples[0].position is not samples[1].position


@pytest.mark.parametrize("bad", [3, PROBE_ROWS + 5])
def test_a_refused_repeated_value_is_reported_where_it_is(bad: int) -> None:
    count = 3 * PROBE_ROWS
    rows = [_row(i, zoom=500.0 if i in (bad, bad + 40) else 2.0) for i in range(count)]
    samples, problems = validate_samples(rows, [(1000 + i, None) for i in range(count)], "klv")
    _, want = _one_by_one([_row(i, zoom=500.0 if i in (bad, bad + 40) else 2.0) for i in range(count)])
    assert len(samples) == count - 2
    assert [p.message for p in problems] == want
    assert "camera.zoom" in want[0]
    assert [p.offset for p in problems] == [1000 + bad, 1040 + bad]


def _packet(centre_lat: float, dlat: float) -> bytes:
    items = [
        (2, T0_US.to_bytes(8, "big")),
        (13, MAPPINGS[13].encode(centre_lat)),
        (14, MAPPINGS[14].encode(7.0)),
        (15, MAPPINGS[15].encode(300.0)),
        (23, MAPPINGS[23].encode(centre_lat)),
        (24, MAPPINGS[24].encode(7.0)),
    ]
    for i in range(4):
        items += [(26 + 2 * i, MAPPINGS[26 + 2 * i].encode(dlat)), (27 + 2 * i, MAPPINGS[27 + 2 * i].encode(0.01))]
    return build_packet(items)


def test_klv_corner_past_the_pole_is_refused_with_the_contracts_words() -> None:
    good, bad = _packet(45.0, 0.01), _packet(89.99, 0.07)
    samples, problems = read_telemetry_bytes(good + bad + good, asset="uav1", fmt="klv")
    assert len(samples) == 2
    [problem] = problems
    assert problem.offset == len(good) and problem.is_damage
    assert problem.message.startswith("values out of range: frame_corners.0.lat: Input should be less than")


def test_a_known_layout_decodes_as_item_by_item() -> None:
    packet = build_packet(
        [
            (2, T0_US.to_bytes(8, "big")),
            (5, MAPPINGS[5].encode(359.0)),
            (6, MAPPINGS[6].encode(-5.0)),
            (90, MAPPINGS[90].encode(-35.0)),  # supersedes tag 6
            (7, b"\x80\x00"),  # the error value: None
            (13, MAPPINGS[13].encode(-33.5)),
            (3, b"MISSION01"),
            (65, bytes([17])),
        ]
    )
    start, end = packet_span(packet, 0)
    values, other, _, _ = _read_items(packet[start : end - 4])
    for _ in range(2):  # the second reading comes from the remembered layout
        (got, got_other), _ = decode_values(packet)
        assert got == values and got_other == other
    assert values["platform_pitch_deg"] == pytest.approx(-35.0, abs=1e-6) and values["platform_roll_deg"] is None


def test_collector_paused_inside_and_restored_after() -> None:
    assert gc.isenabled()
    with gc_paused():
        with gc_paused():
            assert not gc.isenabled()
        assert not gc.isenabled()
    assert gc.isenabled()
    gc.disable()
    try:
        with gc_paused():
            pass
        assert not gc.isenabled()  # it was off before: left off
    finally:
        gc.enable()


def test_values_equal_but_not_the_same_are_not_shared() -> None:
    rows = [_row(i) for i in range(2 * PROBE_ROWS)]
    rows[7]["gimbal"] = {"yaw_deg": 10.0, "pitch_deg": -45.0, "roll_deg": -0.0}
    rows[9]["camera"] = {"zoom": 1, "hfov_deg": 48.0}  # equal to 1.0, not 2.0
    for row in rows[:5]:
        row["gimbal"] = {"yaw_deg": 10.0, "pitch_deg": -45.0, "roll_deg": 0.0}
    samples, _ = validate_samples(rows, [(None, None)] * len(rows), "klv")
    assert [math.copysign(1.0, s.gimbal.roll_deg) for s in samples[5:9] if s.gimbal] == [1.0, 1.0, -1.0, 1.0]
    assert samples[9].camera is not None and samples[9].camera.zoom == 1.0
    assert samples[8].camera is not None and samples[8].camera.zoom == 2.0


def test_objects_frozen_by_the_process_stay_frozen() -> None:
    gc.freeze()
    try:
        frozen = gc.get_freeze_count()
        with gc_paused():
            kept = [[i] for i in range(1000)]
        assert gc.get_freeze_count() == frozen and len(kept) == 1000
    finally:
        gc.unfreeze()


def test_what_the_pause_built_is_old_on_resume() -> None:
    with gc_paused():
        kept = [[i] for i in range(20_000)]
        before = [stats["collections"] for stats in gc.get_stats()]
    after = [stats["collections"] for stats in gc.get_stats()]
    assert after == before and len(kept) == 20_000  # no scan of all of them at the first allocation
