"""The platform's JSON-lines telemetry: round trip and bad lines with their numbers."""

from __future__ import annotations

import io

from shared.protocols.jsonl import dumps_jsonl, parse_jsonl, write_jsonl
from tests.unit.protocols.proto_builders import sample


def test_round_trip_keeps_every_field() -> None:
    samples = [sample(i) for i in range(3)]
    buffer = io.BytesIO()
    assert write_jsonl(samples, buffer) == 3
    assert buffer.getvalue() == dumps_jsonl(samples)
    assert buffer.getvalue().count(b"\n") == 3
    parsed, problems = parse_jsonl(buffer.getvalue())
    assert problems == []
    assert parsed == samples


def test_bad_lines_are_reported_and_skipped() -> None:
    written = [sample(0), sample(1)]
    good = dumps_jsonl(written).decode().splitlines()
    text = "\n".join([good[0], "{not json", "", '{"asset": "x"}', good[1][:50]])
    parsed, problems = parse_jsonl(text)
    assert parsed == written[:1]
    assert [p.line for p in problems] == [2, 4, 5]
    assert "Invalid JSON" in problems[0].message
    assert "sample_time: Field required" in problems[1].message
    assert problems[2].message.startswith("not a telemetry sample (last line cut short?)")
