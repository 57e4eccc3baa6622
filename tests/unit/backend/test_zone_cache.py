"""The zone cache keeps the last good zones while the store is away, and does not ask it again at once."""

from __future__ import annotations

import time
from typing import Any

from pymongo.errors import ServerSelectionTimeoutError

from services.backend.lifecycle.zonecache import ZoneCache

ZONE = {
    "_id": "z1",
    "name": "pier",
    "geometry": {"type": "Polygon", "coordinates": [[[23.0, 37.0], [23.1, 37.0], [23.1, 37.1], [23.0, 37.0]]]},
    "classes": ["person"],
    "dwell_s": 0,
    "severity": "warning",
    "created_key": 1,
}


class Collection:
    """The two calls the cache makes, failing while ``down`` is set."""

    def __init__(self, store: Store) -> None:
        self.store = store

    def find(self, _query: dict[str, Any]) -> Collection:
        self.store.reads += 1
        if self.store.down:
            raise ServerSelectionTimeoutError("database down")
        return self

    def sort(self, *_args: Any) -> list[dict[str, Any]]:
        return [dict(z) for z in self.store.zones]


class Store:
    """A stand-in for the database handle, counting reads."""

    def __init__(self) -> None:
        self.zones = [ZONE]
        self.down = False
        self.reads = 0

    def __getitem__(self, _name: str) -> Collection:
        return Collection(self)


def test_last_good_zones_are_kept_and_reads_back_off_while_the_store_is_down() -> None:
    store = Store()
    cache = ZoneCache(store, ttl_s=0.0, retry_s=0.3)  # type: ignore[arg-type]
    assert [z.zone_id for z in cache.get()] == ["z1"]
    store.down = True
    reads = store.reads
    assert [z.zone_id for z in cache.get()] == ["z1"]  # failed read: the last good zones
    assert store.reads == reads + 1
    for _ in range(20):
        assert [z.zone_id for z in cache.get()] == ["z1"]
    assert store.reads == reads + 1  # no new read during the back-off
    store.down = False
    time.sleep(0.35)
    store.zones = []
    assert cache.get() == [] and store.reads == reads + 2
