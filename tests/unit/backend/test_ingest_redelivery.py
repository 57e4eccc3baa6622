"""A fix built again (a batch retried while the database is down, or a broker redelivery) counts once in its event."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta
from typing import Any

from services.backend.ingest import Ingest
from services.backend.lifecycle.engine import Lifecycle, LifecycleSettings
from services.backend.metrics import Metrics
from shared.bus.delivery import decode
from shared.contracts import topics
from shared.contracts.base import new_id
from shared.contracts.examples import EXAMPLES
from shared.contracts.localization import LocalizedObject
from shared.contracts.topics import TopicKind


def fix(i: int) -> LocalizedObject:
    base = EXAMPLES[TopicKind.LOCALIZED]
    assert isinstance(base, LocalizedObject)
    t0 = datetime(2026, 5, 1, tzinfo=UTC)
    return base.model_copy(update={"id": new_id(), "frame_seq": i, "capture_time": t0 + timedelta(seconds=i)})


def test_a_batch_built_again_does_not_count_its_fixes_twice() -> None:
    lifecycle = Lifecycle(LifecycleSettings(), lambda: [])
    db: Any = None  # build() only turns messages into writes; nothing here reads or writes the store
    ingest = Ingest(db, Metrics(), history_interval_s=1.0, trajectory_interval_s=1.0, lifecycle=lifecycle)
    fixes = [fix(i) for i in range(3)]
    deliveries = [decode(topics.localized(f.asset, f.camera), f.to_json(), False, 0.0) for f in fixes]
    now = datetime.now(UTC)
    for _ in range(3):  # the first try and two retries of the same batch
        writes, failed = ingest.build(deliveries, now)
        assert not failed and len(writes.streamed) == 3  # the fixes themselves are written each time (by id)
    [state] = lifecycle.active.values()
    assert state.fixes == 3 and sum(state.votes.values()) == 3
