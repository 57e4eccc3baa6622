"""Bearer tokens: random secrets handed out once and stored only as their SHA-256 digest."""

from __future__ import annotations

import hashlib
import secrets

PREFIX = "inus_"


def new_token() -> str:
    """A fresh token (43 URL-safe characters of randomness after the ``inus_`` prefix)."""
    return PREFIX + secrets.token_urlsafe(32)


def digest(token: str) -> str:
    """The hex SHA-256 under which a token is stored and looked up."""
    return hashlib.sha256(token.encode()).hexdigest()
