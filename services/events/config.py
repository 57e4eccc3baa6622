"""Typed configuration of the events service (env prefix ``INUS_EVENTS_``)."""

from __future__ import annotations

from urllib.parse import urlsplit

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


class EventsSettings(BaseSettings):
    """Where Cursor-on-Target goes and how long its items stay current."""

    model_config = SettingsConfigDict(env_prefix="INUS_EVENTS_", extra="forbid", populate_by_name=True)

    instance: str = Field(default="0", pattern=r"^[A-Za-z0-9_-]{1,64}$", title="Instance name (presence topic)")
    tak_url: str = Field(
        default="udp://239.2.3.1:6969", title="TAK endpoint: udp://host:port (unicast or multicast) or tcp://host:port"
    )
    stale_s: float = Field(default=30.0, gt=0, le=86_400, title="A running event goes stale after this long (s)")
    uid_prefix: str = Field(default="INUS", pattern=r"^[A-Za-z0-9_.-]{1,32}$", title="Prefix of every CoT uid")
    multicast_ttl: int = Field(default=1, ge=1, le=255, title="TTL of multicast datagrams")

    @field_validator("tak_url")
    @classmethod
    def _url(cls, value: str) -> str:
        parts = urlsplit(value)
        if parts.scheme not in ("udp", "tcp") or not parts.hostname or not parts.port:
            raise ValueError("tak_url must be udp://host:port or tcp://host:port")
        return value
