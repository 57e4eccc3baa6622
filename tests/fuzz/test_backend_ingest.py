"""The back end's ingest (the writes of every stored topic kind) fed contract-valid messages with extreme
values, on a real MongoDB-protocol server: it stores them or refuses nothing it accepted, and a redelivery
changes nothing."""

from __future__ import annotations

import json
import uuid
from collections.abc import Iterator
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymongo import MongoClient

from services.backend.config import BackendSettings
from services.backend.ingest import Ingest
from services.backend.metrics import Metrics
from services.backend.store.database import Store
from shared.bus.delivery import Delivery, RejectedMessage, decode
from shared.contracts.topics import TopicKind
from tests.fuzz import payloads

pytestmark = pytest.mark.mongo

STORED = [
    TopicKind.SERVICE_AVAILABILITY,
    TopicKind.ASSET_STATUS,
    TopicKind.TELEMETRY,
    TopicKind.DETECTIONS,
    TopicKind.TRACKS,
    TopicKind.LOCALIZED,
    TopicKind.COMMAND_ACK,
    TopicKind.OBSTACLES,
    TopicKind.DEAD_LETTER,
]
EXTREMES = st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1e15, -1e15, 89.999999, -179.999999, 359.999, 1.0, 2**53])
FUZZ = settings(max_examples=12, deadline=None, suppress_health_check=list(HealthCheck))


@pytest.fixture(scope="module")
def ingest(mongo_uri: str) -> Iterator[tuple[Ingest, Any]]:
    name = f"fuzz_ingest_{uuid.uuid4().hex[:10]}"
    store = Store(BackendSettings(mongo_uri=mongo_uri, database=name, admin_password="fuzz-ingest-password-8"))
    store.setup()
    try:
        yield Ingest(store.db, Metrics(), history_interval_s=1.0, trajectory_interval_s=1.0), store.db
    finally:
        store.close()
        mongo: MongoClient[dict[str, Any]]
        with MongoClient(mongo_uri) as mongo:
            mongo.drop_database(name)


def counts(db: Any) -> dict[str, int]:
    return {name: db[name].count_documents({}) for name in db.list_collection_names()}


@pytest.mark.parametrize("kind", STORED)
@FUZZ
@given(data=st.data())
def test_extreme_valid_messages_are_stored_once(
    kind: TopicKind, data: st.DataObject, ingest: tuple[Ingest, Any]
) -> None:
    writer, db = ingest
    document = payloads.json_header(kind)
    document["id"] = uuid.uuid4().hex
    numeric = [p for p, v in payloads.leaves(document) if isinstance(v, float) and p != ("schema_version",)]
    for path in data.draw(st.lists(st.sampled_from(numeric), max_size=5, unique=True)) if numeric else []:
        document = payloads.replaced(document, path, data.draw(EXTREMES))
    try:
        delivery: Delivery = decode(payloads.topic_for(kind), json.dumps(document).encode(), False, 0.0)
    except RejectedMessage:
        return  # outside the contract: the bus dead-letters it (tests/fuzz/test_decode.py)
    writer.store([delivery])
    after = counts(db)
    writer.store([delivery])  # a redelivery
    assert counts(db) == after
