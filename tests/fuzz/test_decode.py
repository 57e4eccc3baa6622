"""Hostile payloads through the bus's decode path: every topic kind and command kind either decodes or is
refused with :class:`RejectedMessage`; nothing else ever escapes."""

from __future__ import annotations

import json
import math
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shared.bus.delivery import Delivery, RejectedMessage, decode
from shared.contracts import topics
from shared.contracts.topics import CommandKind, TopicKind
from tests.fuzz import payloads

KINDS = payloads.every_kind()
IDS = [k.value if c is None else f"command-{c.value}" for k, c in KINDS]
FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=10,
)


def outcome(topic: str, payload: bytes) -> Delivery | RejectedMessage:
    """Decode, turning the one documented refusal into a value; any other exception fails the test."""
    try:
        return decode(topic, payload, False, 0.0)
    except RejectedMessage as exc:
        return exc


@pytest.mark.parametrize(("kind", "command"), KINDS, ids=IDS)
def test_the_examples_decode(kind: TopicKind, command: CommandKind | None) -> None:
    result = outcome(payloads.topic_for(kind, command), payloads.valid_payload(kind, command))
    assert isinstance(result, Delivery), result


@pytest.mark.parametrize(("kind", "command"), KINDS, ids=IDS)
@FUZZ
@given(junk=st.binary(max_size=600))
def test_random_bytes_are_refused(kind: TopicKind, command: CommandKind | None, junk: bytes) -> None:
    assert isinstance(outcome(payloads.topic_for(kind, command), junk), RejectedMessage)


@pytest.mark.parametrize(("kind", "command"), KINDS, ids=IDS)
@FUZZ
@given(data=st.data())
def test_truncated_messages_are_refused(kind: TopicKind, command: CommandKind | None, data: st.DataObject) -> None:
    valid = payloads.valid_payload(kind, command)
    if kind is TopicKind.FRAMES:
        cut = data.draw(st.integers(0, 8 + int.from_bytes(valid[4:8], "big")))  # JPEG bytes are the detector's
    else:
        cut = data.draw(st.integers(0, len(valid) - 1))
    assert isinstance(outcome(payloads.topic_for(kind, command), valid[:cut]), RejectedMessage)


@pytest.mark.parametrize(("kind", "command"), KINDS, ids=IDS)
@FUZZ
@given(data=st.data(), value=json_values)
def test_wrongly_typed_fields_decode_or_are_refused(
    kind: TopicKind, command: CommandKind | None, data: st.DataObject, value: Any
) -> None:
    document = payloads.json_header(kind, command)
    path, _ = data.draw(st.sampled_from(list(payloads.leaves(document))))
    result = outcome(
        payloads.topic_for(kind, command), payloads.with_header(kind, payloads.replaced(document, path, value))
    )
    if isinstance(result, Delivery):  # what is accepted must be a valid message of the contract, stable on a round trip
        again = type(result.message).model_validate_json(result.message.to_json())
        assert again == result.message


NON_FINITE_CASES = [
    pytest.param(k, c, v, id=f"{name}-{i}")
    for (k, c), i in zip(KINDS, IDS, strict=True)
    for name, v in (("nan", math.nan), ("inf", math.inf), ("-inf", -math.inf))
]
LENGTH_CASES = [pytest.param(k, c, id=i) for (k, c), i in zip(KINDS, IDS, strict=True)]


@pytest.mark.parametrize(("kind", "command", "value"), NON_FINITE_CASES)
def test_non_finite_numbers_are_refused_everywhere(kind: TopicKind, command: CommandKind | None, value: float) -> None:
    document = payloads.json_header(kind, command)
    numeric = [p for p, v in payloads.leaves(document) if isinstance(v, float | int) and not isinstance(v, bool)]
    assert numeric or kind in (TopicKind.SERVICE_AVAILABILITY, TopicKind.COMMAND, TopicKind.COMMAND_ACK)
    accepted = []
    for path in numeric:
        payload = payloads.with_header(kind, payloads.replaced(document, path, value))
        if isinstance(outcome(payloads.topic_for(kind, command), payload), Delivery):
            accepted.append(".".join(map(str, path)))
    assert accepted == []


@pytest.mark.parametrize(("kind", "command"), LENGTH_CASES)
def test_oversized_strings_are_refused_everywhere(kind: TopicKind, command: CommandKind | None) -> None:
    document = payloads.json_header(kind, command)
    accepted = []
    for path, value in payloads.leaves(document):
        if isinstance(value, str):
            payload = payloads.with_header(kind, payloads.replaced(document, path, value + "x" * 100_000))
            if isinstance(outcome(payloads.topic_for(kind, command), payload), Delivery):
                accepted.append(".".join(map(str, path)))
    assert accepted == []


@pytest.mark.parametrize(("kind", "command"), KINDS, ids=IDS)
@FUZZ
@given(data=st.data(), name=st.text(min_size=1, max_size=12), value=json_values)
def test_unknown_fields_are_refused_at_every_level(
    kind: TopicKind, command: CommandKind | None, data: st.DataObject, name: str, value: Any
) -> None:
    document = payloads.json_header(kind, command)
    objects = [document, *[v for _, v in _objects(document)]]
    target = data.draw(st.sampled_from(range(len(objects))))
    if name in objects[target]:
        return
    objects[target][name] = value
    assert isinstance(outcome(payloads.topic_for(kind, command), payloads.with_header(kind, document)), RejectedMessage)


def _objects(document: Any) -> list[tuple[str, dict[str, Any]]]:
    found: list[tuple[str, dict[str, Any]]] = []
    items = (
        document.items() if isinstance(document, dict) else enumerate(document) if isinstance(document, list) else []
    )
    for key, value in items:
        if isinstance(value, dict):
            found.append((str(key), value))
        if isinstance(value, dict | list):
            found.extend(_objects(value))
    return found


@pytest.mark.parametrize(("kind", "command"), KINDS, ids=IDS)
def test_a_payload_for_another_asset_is_refused(kind: TopicKind, command: CommandKind | None) -> None:
    topic = payloads.topic_for(kind, command)
    if topics.parse(topic).asset is None:
        pytest.skip("this kind's topic names no asset")
    document = payloads.json_header(kind, command)
    holder = document.get("frame", document)
    holder["asset"] = "intruder"
    assert isinstance(outcome(topic, payloads.with_header(kind, document)), RejectedMessage)


@pytest.mark.parametrize("kind", [TopicKind.FRAMES, TopicKind.LIDAR_SCANS])
@FUZZ
@given(size=st.integers(0, 2**32 - 1), tail=st.binary(max_size=64))
def test_binary_header_lengths_that_lie_are_refused(kind: TopicKind, size: int, tail: bytes) -> None:
    valid = payloads.valid_payload(kind)
    real = int.from_bytes(valid[4:8], "big")
    forged = valid[:4] + size.to_bytes(4, "big") + valid[8 : 8 + min(real, 200)] + tail
    result = outcome(payloads.topic_for(kind), forged)
    assert isinstance(result, RejectedMessage) or size == real


@FUZZ
@given(claimed=st.integers(0, 3000), actual=st.integers(0, 64))
def test_scan_point_counts_must_match_the_body(claimed: int, actual: int) -> None:
    head = json.dumps(json.loads(payloads.scan_header(claimed).to_json())).encode()
    body = payloads.scan_points(actual).astype("<f4").tobytes() if actual else b""
    result = outcome(payloads.topic_for(TopicKind.LIDAR_SCANS), b"INL1" + len(head).to_bytes(4, "big") + head + body)
    assert isinstance(result, Delivery) == (claimed == actual)


def test_a_command_on_the_wrong_kind_of_topic_is_refused() -> None:
    zoom = payloads.valid_payload(TopicKind.COMMAND, CommandKind.ZOOM)
    result = outcome(payloads.topic_for(TopicKind.COMMAND, CommandKind.TRACK_STOP), zoom)
    assert isinstance(result, RejectedMessage)


@FUZZ
@given(levels=st.lists(st.text(max_size=10), min_size=1, max_size=8))
def test_unknown_topics_are_refused(levels: list[str]) -> None:
    topic = "/".join(["inus", "v1", *levels])
    result = outcome(topic, payloads.valid_payload(TopicKind.TELEMETRY))
    assert isinstance(result, RejectedMessage) or result.parsed.kind is TopicKind.TELEMETRY


@pytest.mark.parametrize(
    ("path", "value"),
    [
        (("position", "lat"), 90.0001),
        (("position", "lon"), -180.5),
        (("position", "alt_m"), -1e6),
        (("position", "alt_m"), 1e9),
        (("platform", "pitch_deg"), 1e4),
        (("gimbal", "roll_deg"), -721.0),
        (("camera", "zoom"), 0.0),
        (("camera", "hfov_deg"), 0.0),
        (("camera", "hfov_deg"), 400.0),
        (("velocity", "north"), 1e5),
        (("sample_time",), "10000-01-01T00:00:00Z"),
        (("sample_time",), "2026-06-01T12:00:00"),
        (("timestamp",), "yesterday"),
        (("source",), "telepathy"),
        (("asset",), ""),
    ],
)
def test_telemetry_with_impossible_values_is_refused(path: tuple[str, ...], value: Any) -> None:
    document = payloads.replaced(payloads.json_header(TopicKind.TELEMETRY), path, value)
    result = outcome(payloads.topic_for(TopicKind.TELEMETRY), json.dumps(document).encode())
    assert isinstance(result, RejectedMessage), path
