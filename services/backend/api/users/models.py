"""Request and response models of the users domain."""

from __future__ import annotations

from typing import Annotated

from pydantic import AwareDatetime, Field, StringConstraints

from services.backend.api.common import StrictModel
from services.backend.security.principals import Role

Username = Annotated[str, StringConstraints(pattern=r"^[A-Za-z0-9_.@-]{1,64}$")]


class LoginRequest(StrictModel):
    """User name and password."""

    username: str = Field(min_length=1, max_length=64, title="User name")
    password: str = Field(min_length=1, max_length=1024, title="Password")


class UserItem(StrictModel):
    """A user (never its password)."""

    username: str = Field(title="User name")
    role: Role = Field(title="viewer, officer or admin")
    enabled: bool = Field(title="Whether the user may log in and use its tokens")
    created_at: AwareDatetime = Field(title="Created")
    created_by: str = Field(title="Created by")
    updated_at: AwareDatetime = Field(title="Last changed")


class LoginResponse(StrictModel):
    """A session token for the web workstation: send it as ``Authorization: Bearer <token>``."""

    token: str = Field(title="Session token (shown once)")
    token_type: str = Field(default="Bearer", title="Token type")
    expires_at: AwareDatetime = Field(title="When the session ends")
    user: UserItem = Field(title="Who logged in")


class UserList(StrictModel):
    """Every user."""

    items: list[UserItem] = Field(title="Users by name")


class UserCreate(StrictModel):
    """A new user."""

    username: Username = Field(title="User name")
    role: Role = Field(title="Role")
    password: str = Field(min_length=1, max_length=1024, title="Password")


class UserUpdate(StrictModel):
    """Changes to a user; omitted fields stay."""

    role: Role | None = Field(default=None, title="New role")
    password: str | None = Field(default=None, min_length=1, max_length=1024, title="New password")
    enabled: bool | None = Field(default=None, title="Enable or disable")


class TokenCreate(StrictModel):
    """An API token for a C2 system, acting as one user (and its role)."""

    name: str = Field(min_length=1, max_length=100, title="What the token is for")
    user: Username = Field(title="User the token acts as")
    expires_in_s: int | None = Field(default=None, ge=60, le=10 * 365 * 86400, title="Lifetime (s); null: no expiry")


class TokenItem(StrictModel):
    """An API token (never the secret)."""

    token_id: str = Field(title="Public id (to revoke it)")
    name: str = Field(title="What it is for")
    user: str = Field(title="User it acts as")
    created_by: str = Field(title="Admin who created it")
    created_at: AwareDatetime = Field(title="Created")
    expires_at: AwareDatetime | None = Field(default=None, title="Expiry")


class TokenCreated(TokenItem):
    """A new API token: the secret is shown only in this response."""

    token: str = Field(title="The secret; send it as Authorization: Bearer <token>")


class TokenList(StrictModel):
    """Every API token."""

    items: list[TokenItem] = Field(title="Tokens, newest first")
