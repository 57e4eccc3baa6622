"""HTTP routes of the users domain: login, users and API tokens."""

from __future__ import annotations

from flask import request

from services.backend.api.users import service
from services.backend.api.users.models import (
    LoginRequest,
    LoginResponse,
    TokenCreate,
    TokenCreated,
    TokenList,
    UserCreate,
    UserItem,
    UserList,
    UserUpdate,
)
from services.backend.http.auth import current
from services.backend.http.context import ctx
from services.backend.http.errors import ApiError
from services.backend.http.routing import Api
from services.backend.security.principals import Role
from services.backend.store import users

api = Api("users", "users", "/api/v1")


def _client() -> str:
    if ctx().settings.trust_forwarded_for:
        forwarded = request.headers.get("X-Forwarded-For", "")
        if forwarded:
            return forwarded.split(",")[0].strip()[:64]
    return request.remote_addr or "unknown"


@api.route(
    "POST", "/auth/login", summary="Log in: a session token", role=None, body=LoginRequest, response=LoginResponse
)
def login(body: LoginRequest) -> LoginResponse:
    """Failed logins back off per (user name, client address) and per address; successes never count."""
    return service.login(context=ctx(), username=body.username, password=body.password, client=_client())


@api.route("POST", "/auth/logout", summary="End this session (or revoke this token)", role=Role.VIEWER, status=204)
def logout() -> None:
    """The token the request came with stops working."""
    service.logout(context=ctx(), principal=current())


@api.route("GET", "/auth/me", summary="Who am I", role=Role.VIEWER, response=UserItem)
def me() -> UserItem:
    """The user behind the token."""
    doc = users.get_user(ctx().store.db, username=current().username)
    if doc is None:
        raise ApiError(401, "unauthorized", "the user no longer exists")
    return service.user_item(doc)


@api.route("GET", "/users", summary="List users", role=Role.ADMIN, response=UserList)
def list_users() -> UserList:
    """Admins only."""
    return UserList(items=[service.user_item(d) for d in users.list_users(ctx().store.db)])


@api.route("POST", "/users", summary="Create a user", role=Role.ADMIN, body=UserCreate, response=UserItem, status=201)
def create_user(body: UserCreate) -> UserItem:
    """Admins only; the password is stored as a salted scrypt hash."""
    return service.create_user(context=ctx(), body=body, by=current().username)


@api.route("PATCH", "/users/<username>", summary="Change a user", role=Role.ADMIN, body=UserUpdate, response=UserItem)
def update_user(username: str, body: UserUpdate) -> UserItem:
    """Role, password, enabled."""
    return service.update_user(context=ctx(), username=username, body=body, by=current().username)


@api.route("DELETE", "/users/<username>", summary="Delete a user and its tokens", role=Role.ADMIN, status=204)
def delete_user(username: str) -> None:
    """Admins only; never the last admin."""
    service.delete_user(context=ctx(), username=username, by=current().username)


@api.route("GET", "/tokens", summary="List API tokens", role=Role.ADMIN, response=TokenList)
def list_tokens() -> TokenList:
    """Never the secrets."""
    return TokenList(items=service.list_tokens(db=ctx().store.db))


@api.route(
    "POST",
    "/tokens",
    summary="Create an API token for a C2 system",
    role=Role.ADMIN,
    body=TokenCreate,
    response=TokenCreated,
    status=201,
)
def create_token(body: TokenCreate) -> TokenCreated:
    """The secret is in this response only; the store keeps its SHA-256."""
    return service.create_token(context=ctx(), body=body, by=current().username)


@api.route("DELETE", "/tokens/<token_id>", summary="Revoke an API token", role=Role.ADMIN, status=204)
def revoke_token(token_id: str) -> None:
    """By its public id."""
    service.revoke_token(context=ctx(), token_id=token_id, by=current().username)
