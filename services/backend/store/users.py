"""Users (role, password hash) and their tokens (sessions and API tokens), stored as SHA-256 digests."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pymongo.errors import DuplicateKeyError

from services.backend.store.database import Db
from services.backend.store.documents import revive_times
from services.backend.store.keys import time_prefix

USERS = "users"
TOKENS = "tokens"
TIMES = frozenset({"updated_at"})
NEVER = "~"  # sorts after every time prefix: a token without expiry is never purged


class UserExists(ValueError):
    """A user of that name exists already."""


def create_user(
    db: Db, *, username: str, role: str, password_hash: str, created_by: str, now: datetime
) -> dict[str, Any]:
    """Insert a user; raises :class:`UserExists`."""
    doc = {
        "_id": username,
        "role": role,
        "password_hash": password_hash,
        "enabled": True,
        "created_at": now,
        "created_by": created_by,
        "updated_at": now,
    }
    try:
        db[USERS].insert_one(doc)
    except DuplicateKeyError as exc:
        raise UserExists(username) from exc
    return doc


def get_user(db: Db, *, username: str) -> dict[str, Any] | None:
    """One user by name."""
    return revive_times(db[USERS].find_one({"_id": str(username)}), TIMES)


def list_users(db: Db) -> list[dict[str, Any]]:
    """Every user by name."""
    return [revive_times(d, TIMES) or d for d in db[USERS].find({}).sort("_id", 1)]


def update_user(db: Db, *, username: str, fields: dict[str, Any], now: datetime) -> bool:
    """Set fields of a user (role, password_hash, enabled); returns whether it exists."""
    allowed = {k: v for k, v in fields.items() if k in ("role", "password_hash", "enabled")}
    result = db[USERS].update_one({"_id": str(username)}, {"$set": {**allowed, "updated_at": now}})
    return result.matched_count > 0


def delete_user(db: Db, *, username: str) -> bool:
    """Remove a user and every token of theirs; returns whether it existed."""
    db[TOKENS].delete_many({"user": str(username)})
    return db[USERS].delete_one({"_id": str(username)}).deleted_count > 0


def count_admins(db: Db) -> int:
    """How many enabled admins exist."""
    return sum(1 for u in db[USERS].find({"role": "admin"}) if u.get("enabled"))


def add_token(
    db: Db,
    *,
    digest: str,
    user: str,
    kind: str,
    name: str,
    created_by: str,
    now: datetime,
    expires_at: datetime | None,
) -> dict[str, Any]:
    """Store a token's digest; its public id is the digest's first 16 hex digits."""
    doc = {
        "_id": digest,
        "token_id": digest[:16],
        "user": user,
        "kind": kind,
        "name": name,
        "created_by": created_by,
        "created_at": now,
        "expires_at": expires_at,
        "expires_key": time_prefix(expires_at) if expires_at else NEVER,
    }
    db[TOKENS].insert_one(doc)
    return doc


def get_token(db: Db, *, digest: str) -> dict[str, Any] | None:
    """A token by digest."""
    return db[TOKENS].find_one({"_id": str(digest)})


def list_tokens(db: Db, *, kind: str) -> list[dict[str, Any]]:
    """Every token of one kind, newest first."""
    return sorted(db[TOKENS].find({"kind": str(kind)}), key=lambda d: d["created_at"], reverse=True)


def delete_token(db: Db, *, token_id: str | None = None, digest: str | None = None) -> bool:
    """Revoke a token by public id or digest; returns whether it existed."""
    query = {"_id": str(digest)} if digest is not None else {"token_id": str(token_id)}
    return db[TOKENS].delete_one(query).deleted_count > 0
