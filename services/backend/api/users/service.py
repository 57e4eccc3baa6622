"""Users and tokens: login with rate limits, user management, API tokens, the initial admin."""

from __future__ import annotations

import logging
import math
import secrets
from datetime import timedelta
from typing import Any

from services.backend.api.users.models import (
    LoginResponse,
    TokenCreate,
    TokenCreated,
    TokenItem,
    UserCreate,
    UserItem,
    UserUpdate,
)
from services.backend.config import BackendSettings
from services.backend.http.context import BackendContext
from services.backend.http.errors import ApiError
from services.backend.security.passwords import hash_password, verify_password, weakness
from services.backend.security.principals import Principal, Role
from services.backend.security.tokens import digest, new_token
from services.backend.store import users
from services.backend.store.database import Db
from shared.contracts.base import utc_now

logger = logging.getLogger(__name__)

SESSION = "session"
API = "api"
_USER = frozenset(UserItem.model_fields) - {"username"}
_TOKEN = frozenset(TokenItem.model_fields)


def user_item(doc: dict[str, Any]) -> UserItem:
    """A stored user as the API shows it."""
    return UserItem.model_validate(
        {**{k: doc[k] for k in _USER}, "username": doc["_id"], "enabled": bool(doc["enabled"])}
    )


def _token_item(doc: dict[str, Any]) -> TokenItem:
    return TokenItem.model_validate({k: doc.get(k) for k in _TOKEN})


def _check_password(settings: BackendSettings, username: str, password: str) -> None:
    reason = weakness(username, password, settings.min_password_length)
    if reason:
        raise ApiError(400, "weak_password", f"password refused: {reason}")


def login(*, context: BackendContext, username: str, password: str, client: str) -> LoginResponse:
    """A session token for valid credentials; 401 otherwise; 429 while this user and address, or this address, waits.

    Only failures count, per (user name, address) and per address: an attacker hammering an account from
    one address makes that address wait, never the owner logging in from another.
    """
    limits = context.limits
    pair = (username, client)
    wait = max(limits.pairs.retry_after(pair), limits.addresses.retry_after(client))
    if wait > 0:
        raise ApiError(
            429,
            "rate_limited",
            "too many failed logins from this address; try again later",
            headers={"Retry-After": str(max(1, math.ceil(wait)))},
        )
    db = context.store.db
    user = users.get_user(db, username=username)
    valid = verify_password(password, user["password_hash"] if user else None)
    if user is None or not valid or not user.get("enabled"):
        limits.pairs.fail(pair)
        limits.addresses.fail(client)
        logger.info("failed login for %r from %s", username[:64], client)
        raise ApiError(401, "invalid_credentials", "wrong user name or password")
    limits.pairs.clear(pair)
    now = utc_now()
    token = new_token()
    expires = now + timedelta(seconds=context.settings.session_ttl_s)
    users.add_token(
        db,
        digest=digest(token),
        user=username,
        kind=SESSION,
        name="login",
        created_by=username,
        now=now,
        expires_at=expires,
    )
    return LoginResponse(token=token, expires_at=expires, user=user_item(user))


def logout(*, context: BackendContext, principal: Principal) -> None:
    """End the session (or revoke the API token) the request came with."""
    users.delete_token(context.store.db, digest=principal.token_digest)
    context.token_cache.drop(principal.token_digest)


def create_user(*, context: BackendContext, body: UserCreate, by: str) -> UserItem:
    """A new user; 409 when the name is taken."""
    _check_password(context.settings, body.username, body.password)
    try:
        doc = users.create_user(
            context.store.db,
            username=body.username,
            role=body.role.value,
            password_hash=hash_password(body.password),
            created_by=by,
            now=utc_now(),
        )
    except users.UserExists as exc:
        raise ApiError(409, "user_exists", f"user {body.username!r} exists already") from exc
    logger.info("%s created user %s (%s)", by, body.username, body.role.value)
    return user_item(doc)


def _keeps_an_admin(db: Db, username: str, role: Role | None, enabled: bool | None) -> bool:
    doc = users.get_user(db, username=username)
    if doc is None or doc["role"] != Role.ADMIN.value or not doc.get("enabled"):
        return True
    losing = (role is not None and role is not Role.ADMIN) or enabled is False
    return not losing or users.count_admins(db) > 1


def update_user(*, context: BackendContext, username: str, body: UserUpdate, by: str) -> UserItem:
    """Change a user's role, password or enabled state (never the last enabled admin's rights)."""
    db = context.store.db
    if users.get_user(db, username=username) is None:
        raise ApiError(404, "not_found", f"no user {username!r}")
    if not _keeps_an_admin(db, username, body.role, body.enabled):
        raise ApiError(409, "last_admin", "the last enabled admin cannot lose the admin role")
    fields: dict[str, Any] = {}
    if body.role is not None:
        fields["role"] = body.role.value
    if body.enabled is not None:
        fields["enabled"] = body.enabled
    if body.password is not None:
        _check_password(context.settings, username, body.password)
        fields["password_hash"] = hash_password(body.password)
    users.update_user(db, username=username, fields=fields, now=utc_now())
    context.token_cache.drop()
    logger.info("%s changed user %s: %s", by, username, sorted(fields))
    doc = users.get_user(db, username=username)
    assert doc is not None
    return user_item(doc)


def delete_user(*, context: BackendContext, username: str, by: str) -> None:
    """Remove a user and its tokens (never the last enabled admin)."""
    db = context.store.db
    if not _keeps_an_admin(db, username, Role.VIEWER, False):
        raise ApiError(409, "last_admin", "the last enabled admin cannot be deleted")
    if not users.delete_user(db, username=username):
        raise ApiError(404, "not_found", f"no user {username!r}")
    context.token_cache.drop()
    logger.info("%s deleted user %s", by, username)


def create_token(*, context: BackendContext, body: TokenCreate, by: str) -> TokenCreated:
    """A new API token for an existing user."""
    db = context.store.db
    if users.get_user(db, username=body.user) is None:
        raise ApiError(404, "not_found", f"no user {body.user!r}")
    now = utc_now()
    token = new_token()
    expires = None if body.expires_in_s is None else now + timedelta(seconds=body.expires_in_s)
    doc = users.add_token(
        db, digest=digest(token), user=body.user, kind=API, name=body.name, created_by=by, now=now, expires_at=expires
    )
    logger.info("%s created API token %s for %s", by, doc["token_id"], body.user)
    return TokenCreated.model_validate({**_token_item(doc).model_dump(), "token": token})


def list_tokens(*, db: Db) -> list[TokenItem]:
    """Every API token."""
    return [_token_item(d) for d in users.list_tokens(db, kind=API)]


def revoke_token(*, context: BackendContext, token_id: str, by: str) -> None:
    """Revoke an API token by its public id."""
    if not users.delete_token(context.store.db, token_id=token_id):
        raise ApiError(404, "not_found", f"no token {token_id!r}")
    context.token_cache.drop()
    logger.info("%s revoked API token %s", by, token_id)


def ensure_admin(*, db: Db, settings: BackendSettings) -> str | None:
    """Create the initial admin when missing; returns a generated password (development only) to show once."""
    if users.get_user(db, username=settings.admin_username) is not None:
        return None
    generated = None
    if settings.admin_password is not None and settings.admin_password.get_secret_value():
        password = settings.admin_password.get_secret_value()
    else:
        generated = password = secrets.token_urlsafe(18)
    try:
        users.create_user(
            db,
            username=settings.admin_username,
            role=Role.ADMIN.value,
            password_hash=hash_password(password),
            created_by="environment",
            now=utc_now(),
        )
    except users.UserExists:
        return None
    logger.info("created the initial admin %s", settings.admin_username)
    return generated
