"""Roles, authenticated principals and a short-lived cache of checked tokens."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from enum import StrEnum


class Role(StrEnum):
    """What a user may do: viewers read, officers also command, admins also manage users and tokens."""

    VIEWER = "viewer"
    OFFICER = "officer"
    ADMIN = "admin"


RANK = {Role.VIEWER: 0, Role.OFFICER: 1, Role.ADMIN: 2}


@dataclass(frozen=True, slots=True)
class Principal:
    """An authenticated caller."""

    username: str
    role: Role
    token_kind: str
    token_digest: str

    def may(self, role: Role) -> bool:
        """Whether this caller has at least ``role``."""
        return RANK[self.role] >= RANK[role]


class TokenCache:
    """Recently checked tokens, trusted for a few seconds without a database lookup."""

    def __init__(self, ttl_s: float) -> None:
        self._ttl_s = ttl_s
        self._items: dict[str, tuple[float, Principal]] = {}
        self._lock = threading.Lock()

    def get(self, key: str) -> Principal | None:
        """The cached principal of a token digest, if fresh."""
        with self._lock:
            item = self._items.get(key)
            if item is None or item[0] < time.monotonic():
                self._items.pop(key, None)
                return None
            return item[1]

    def put(self, key: str, principal: Principal) -> None:
        """Remember a checked token."""
        if self._ttl_s <= 0:
            return
        with self._lock:
            if len(self._items) > 10_000:
                self._items.clear()
            self._items[key] = (time.monotonic() + self._ttl_s, principal)

    def drop(self, key: str | None = None) -> None:
        """Forget one token (or all)."""
        with self._lock:
            if key is None:
                self._items.clear()
            else:
                self._items.pop(key, None)
