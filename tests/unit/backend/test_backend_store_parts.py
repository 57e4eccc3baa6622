"""Pure store pieces: sort keys, filter building, downsampling, batch writes."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

from services.backend.store.documents import message_doc, public, revive_times
from services.backend.store.downsample import Downsampler
from services.backend.store.keys import bucket, sort_key, time_prefix
from services.backend.store.query import Box, Window, at_least, inside, key_range, one_of
from services.backend.store.writes import Writes
from shared.contracts.examples import EXAMPLES
from shared.contracts.localization import LocalizedObject
from shared.contracts.topics import TopicKind

T = datetime(2026, 1, 2, 3, 4, 5, 678000, tzinfo=UTC)


def test_sort_keys_order_by_time_then_id() -> None:
    keys = [
        sort_key(T + timedelta(milliseconds=ms), ident) for ms, ident in [(0, "b"), (1, "a"), (0, "a"), (1000, "0")]
    ]
    assert sorted(keys) == [keys[2], keys[0], keys[1], keys[3]]
    assert time_prefix(T) == "1767323045678" and sort_key(T, "x").startswith(time_prefix(T))
    assert time_prefix(datetime(1960, 1, 1, tzinfo=UTC)) == "0000000000000"
    assert bucket(T, 1.0) == bucket(T + timedelta(milliseconds=300), 1.0) != bucket(T + timedelta(seconds=1), 1.0)


def test_key_range_merges_time_range_and_cursor() -> None:
    start, end = T, T + timedelta(hours=1)
    assert key_range(Window()) == {}
    assert key_range(Window(start, end)) == {"sk": {"$gte": time_prefix(start), "$lt": time_prefix(end)}}
    cursor = sort_key(T + timedelta(minutes=5), "abc")
    assert key_range(Window(start, end, cursor, True)) == {"sk": {"$gte": time_prefix(start), "$lt": cursor}}
    assert key_range(Window(start, end, cursor, False)) == {"sk": {"$gt": cursor, "$lt": time_prefix(end)}}
    assert key_range(Window(None, end, "1", True)) == {"sk": {"$lt": "1"}}


def test_filters_are_typed_values_only() -> None:
    assert one_of("label", None) == {} and one_of("label", ["person"]) == {"label": "person"}
    assert one_of("asset", ["a", "b"]) == {"asset": {"$in": ["a", "b"]}}
    assert at_least("score", 0.5) == {"score": {"$gte": 0.5}} and at_least("score", None) == {}
    box = inside(Box(1, 2, 3, 4))
    assert box == {"position.lat": {"$gte": 2.0, "$lte": 4.0}, "position.lon": {"$gte": 1.0, "$lte": 3.0}}


def test_message_documents_round_trip() -> None:
    message = LocalizedObject.model_validate(EXAMPLES[TopicKind.LOCALIZED].model_dump())
    doc = message_doc(message, key=message.capture_time, seq=7, stored_at=T)
    assert doc["_id"] == message.id and "id" not in doc and doc["seq"] == 7
    assert doc["sk"] == sort_key(message.capture_time, message.id)
    assert type(message).model_validate(public(doc)) == message


def test_revive_times_fixes_naive_strings() -> None:
    doc = {"a": "2026-01-02 03:04:05.678000", "b": datetime(2026, 1, 2), "c": "not a time", "d": T}
    out = revive_times(doc, frozenset({"a", "b", "c", "d", "missing"}))
    assert out is not None and out["a"] == T and out["b"].tzinfo is UTC and out["c"] == "not a time"
    assert revive_times(None, frozenset({"a"})) is None


def test_downsampler_admits_one_per_bucket_in_order() -> None:
    sampler = Downsampler(size=2)
    assert [sampler.admit("a", b) for b in (1, 1, 2, 1, 3)] == [True, False, True, False, True]
    assert sampler.admit("b", 1) and sampler.admit("c", 1)
    assert sampler.admit("a", 1)  # "a" was forgotten (bounded size)


def test_writes_number_streamed_documents_in_order() -> None:
    writes = Writes(streamed=[("x", {}), ("y", {})])
    writes.extend(Writes(streamed=[("z", {})], inserts=[("w", {})]))
    writes.number(10)
    assert [d["seq"] for _, d in writes.streamed] == [10, 11, 12] and "seq" not in writes.inserts[0][1]
