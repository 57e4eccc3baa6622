"""Who is calling: bearer tokens (login sessions and API tokens) checked against the store, and roles."""

from __future__ import annotations

from flask import g, request

from services.backend.http.context import ctx
from services.backend.http.errors import ApiError
from services.backend.security.principals import Principal, Role
from services.backend.security.tokens import digest
from services.backend.store import users
from shared.contracts.base import utc_now


def bearer(allow_query: bool) -> str | None:
    """The token of the request: ``Authorization: Bearer``, or ``access_token`` where a route allows it."""
    header = request.headers.get("Authorization", "")
    scheme, _, value = header.partition(" ")
    if scheme.lower() == "bearer" and value.strip():
        return value.strip()
    if allow_query:
        token = request.args.get("access_token")
        if token:
            return token
    return None


def resolve(token: str) -> Principal | None:
    """The principal of a token, or None when it is unknown, expired or its user is disabled."""
    context = ctx()
    key = digest(token)
    cached = context.token_cache.get(key)
    if cached is not None:
        return cached
    db = context.store.db
    doc = users.get_token(db, digest=key)
    if doc is None:
        return None
    expires = doc.get("expires_at")
    if expires is not None and expires <= utc_now():
        return None
    user = users.get_user(db, username=str(doc["user"]))
    if user is None or not user.get("enabled"):
        return None
    principal = Principal(str(user["_id"]), Role(str(user["role"])), str(doc["kind"]), key)
    context.token_cache.put(key, principal)
    return principal


def authorize(role: Role | None, allow_query: bool = False) -> Principal | None:
    """Check the caller has ``role`` (None: public route); raises 401 or 403 as JSON."""
    if role is None:
        return None
    token = bearer(allow_query)
    principal = resolve(token) if token else None
    if principal is None:
        raise ApiError(
            401,
            "unauthorized",
            "a valid bearer token is required" if token is None else "the token is invalid or expired",
            headers={"WWW-Authenticate": 'Bearer realm="inus"'},
        )
    if not principal.may(role):
        raise ApiError(403, "forbidden", f"this needs the {role.value} role; you are {principal.role.value}")
    g.principal = principal
    return principal


def current() -> Principal:
    """The authenticated caller of this request (routes with a role only)."""
    principal: Principal = g.principal
    return principal
