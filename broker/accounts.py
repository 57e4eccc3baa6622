"""Broker accounts per role, read from ``INUS_BROKER_*`` environment variables, with password checks."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Annotated, Any

from pydantic import Field, field_validator, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

from shared.contracts import topics
from shared.settings.strength import MIN_SECRET_LENGTH
from shared.settings.strength import weakness as secret_weakness

logger = logging.getLogger(__name__)

ENV_PREFIX = "INUS_BROKER_"
MIN_PRODUCTION_LENGTH = MIN_SECRET_LENGTH


class Role(StrEnum):
    """What an account may do on the bus (see broker/make_acl.py)."""

    ASSET = "asset"
    SERVICE = "service"
    BACKEND = "backend"
    READONLY = "readonly"
    BRIDGE = "bridge"


class AccountError(ValueError):
    """Accounts that cannot be turned into a password file."""


@dataclass(frozen=True, slots=True)
class Account:
    """One broker user: its name (a topic level of the tree), role and clear-text password."""

    username: str
    role: Role
    password: str


def _names(value: Any) -> list[str]:
    if isinstance(value, str):
        value = [part for part in value.replace(",", " ").split() if part]
    return [topics.check_name(str(name), "user name") for name in value]


UserList = Annotated[list[str], NoDecode]


class AccountSettings(BaseSettings):
    """Which user names exist in each role (comma- or space-separated lists)."""

    model_config = SettingsConfigDict(env_prefix=ENV_PREFIX, extra="forbid")

    asset_users: UserList = Field(default_factory=list, title="Asset user names (each equals its asset name)")
    service_users: UserList = Field(
        default_factory=lambda: ["ingest", "detection", "tracking", "localization", "usv_fusion"],
        title="Processing service user names (each equals its service name)",
    )
    backend_users: UserList = Field(default_factory=lambda: ["backend"], title="Back-end user names")
    readonly_users: UserList = Field(default_factory=list, title="Read-only external consumer user names")
    bridge_users: UserList = Field(
        default_factory=lambda: ["events"],
        title="Bridge user names: read what they forward to other systems (events: Cursor-on-Target to TAK)",
    )

    @field_validator("asset_users", "service_users", "backend_users", "readonly_users", "bridge_users", mode="before")
    @classmethod
    def _split(cls, value: Any) -> list[str]:
        return _names(value)

    @model_validator(mode="after")
    def _unique(self) -> AccountSettings:
        seen: dict[str, str] = {}
        for role, names in self.by_role().items():
            for name in names:
                key = password_variable(name)
                if key in seen:
                    raise ValueError(f"user {name!r} ({role}) clashes with {seen[key]!r}: both read {key}")
                seen[key] = name
        return self

    def by_role(self) -> dict[Role, list[str]]:
        """User names per role."""
        return {
            Role.ASSET: self.asset_users,
            Role.SERVICE: self.service_users,
            Role.BACKEND: self.backend_users,
            Role.READONLY: self.readonly_users,
            Role.BRIDGE: self.bridge_users,
        }


def password_variable(username: str) -> str:
    """The environment variable that holds one user's own password."""
    return f"{ENV_PREFIX}PASSWORD_{username.upper().replace('-', '_')}"


def role_password_variable(role: Role) -> str:
    """The environment variable that holds the password shared by a role's users without their own."""
    return f"{ENV_PREFIX}{role.value.upper()}_PASSWORD"


def weakness(username: str, password: str) -> str | None:
    """Why a password is unfit for production, or None when it is acceptable (the platform's one rule)."""
    return secret_weakness(password, username=username, min_length=MIN_PRODUCTION_LENGTH)


def load_accounts(settings: AccountSettings, env: Mapping[str, str], *, production: bool) -> list[Account]:
    """Resolve every user's password from ``env``; in production refuse weak or role-shared asset passwords."""
    accounts: list[Account] = []
    problems: list[str] = []
    for role, names in settings.by_role().items():
        for name in names:
            own = env.get(password_variable(name), "")
            shared = env.get(role_password_variable(role), "")
            password = own or shared
            if not password:
                problems.append(f"{name} ({role}): set {password_variable(name)} or {role_password_variable(role)}")
                continue
            if production:
                reason = weakness(name, password)
                if reason:
                    problems.append(f"{name} ({role}): password refused because {reason}")
                    continue
                if role is Role.ASSET and not own:
                    problems.append(
                        f"{name} (asset): each asset needs its own password in {password_variable(name)};"
                        " a shared one would let one asset log in as another"
                    )
                    continue
            accounts.append(Account(name, role, password))
    if problems:
        raise AccountError("broker accounts refused:\n  " + "\n  ".join(problems))
    if not accounts:
        raise AccountError("no broker accounts configured")
    logger.info("broker accounts: %s", ", ".join(f"{a.username}={a.role}" for a in accounts))
    return accounts
