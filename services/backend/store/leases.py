"""Leases of the lifecycle's partitions and the heartbeats of the instances that hold them.

One document per partition (``_id`` ``p{k}``: ``owner``, ``expires`` in epoch seconds) and one per live
instance (``m:{instance}``: ``expires``). A lease is taken with a conditional update (free, expired, or the
taker's own), so two instances never hold one partition at once; its holder renews it well before it expires.
"""

from __future__ import annotations

from pymongo.errors import DuplicateKeyError

from services.backend.store.database import Db

LEASES = "lifecycle_leases"
MEMBER = "m:"


def partition_key(partition: int) -> str:
    """The document id of a partition's lease."""
    return f"p{partition}"


def heartbeat(db: Db, member: str, now: float, ttl_s: float) -> None:
    """Say that ``member`` is alive until ``now + ttl_s``."""
    db[LEASES].update_one({"_id": MEMBER + member}, {"$set": {"expires": now + ttl_s}}, upsert=True)


def leave(db: Db, member: str) -> None:
    """``member`` stops: it no longer counts for the fair share."""
    db[LEASES].delete_one({"_id": MEMBER + member})


def members(db: Db, now: float) -> list[str]:
    """The instances alive at ``now``, sorted."""
    found = db[LEASES].find({"_id": {"$regex": f"^{MEMBER}"}, "expires": {"$gt": now}}, {"_id": 1})
    return sorted(str(d["_id"])[len(MEMBER) :] for d in found)


def claim(db: Db, partition: int, member: str, now: float, ttl_s: float) -> bool:
    """Take the partition's lease when it is free, expired or ``member``'s already; whether ``member`` holds it."""
    key = partition_key(partition)
    claimed = {"$set": {"owner": member, "expires": now + ttl_s}}
    # two updates, not one with ``$or``: nx-27017 drops the ``_id`` condition beside an ``$or``
    for condition in ({"owner": member}, {"expires": {"$lt": now}}):
        if db[LEASES].update_one({"_id": key, **condition}, claimed).matched_count:
            return True
    try:
        db[LEASES].insert_one({"_id": key, "owner": member, "expires": now + ttl_s})
    except DuplicateKeyError:
        return False  # held by another instance
    return True


def renew(db: Db, partition: int, member: str, now: float, ttl_s: float) -> bool:
    """Extend ``member``'s lease; False when it is not ``member``'s any more."""
    renewed = db[LEASES].update_one(
        {"_id": partition_key(partition), "owner": member}, {"$set": {"expires": now + ttl_s}}
    )
    return renewed.matched_count == 1


def release(db: Db, partition: int, member: str) -> None:
    """Give the lease up at once (its next holder need not wait for it to expire)."""
    db[LEASES].update_one({"_id": partition_key(partition), "owner": member}, {"$set": {"expires": 0.0}})
