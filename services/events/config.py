"""Typed configuration of the events service (env prefix ``INUS_EVENTS_``)."""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Any, Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

from shared.settings.endpoints import check_tak_url
from shared.staleness import budget_field

Affiliation = Literal["p", "u", "a", "f", "n", "s", "h", "j", "k", "o"]
"""CoT affiliation letters: pending, unknown, assumed friend, friend, neutral, suspect, hostile, joker, faker, none."""


class Source(StrEnum):
    """What the bridge sends to TAK."""

    EVENTS = "events"
    TRACKS = "tracks"
    OBSTACLES = "obstacles"
    ASSETS = "assets"


class EventsSettings(BaseSettings):
    """Where Cursor-on-Target goes, what is sent, how often, and how long its items stay current."""

    model_config = SettingsConfigDict(env_prefix="INUS_EVENTS_", extra="forbid", populate_by_name=True)

    instance: str = Field(default="0", pattern=r"^[A-Za-z0-9_-]{1,64}$", title="Instance name (presence topic)")
    staleness_budget_s: float = budget_field(10.0, "objects (events, tracks, obstacles) instead of sending them to TAK")
    tak_url: str = Field(
        default="udp://239.2.3.1:6969", title="TAK endpoint: udp://host:port (unicast or multicast) or tcp://host:port"
    )
    sources: Annotated[list[Source], NoDecode] = Field(
        default_factory=lambda: list(Source), min_length=1, title="What to send (comma-separated)"
    )
    stale_s: float = Field(default=30.0, gt=0, le=86_400, title="A running object event goes stale after this long (s)")
    track_stale_s: float = Field(default=10.0, gt=0, le=86_400, title="A track fix goes stale after this long (s)")
    obstacle_stale_s: float = Field(
        default=10.0, gt=0, le=86_400, title="A USV obstacle goes stale after this long (s)"
    )
    asset_stale_s: float = Field(
        default=60.0, gt=0, le=86_400, title="An online asset's position goes stale after this long (s)"
    )
    min_interval_s: float = Field(
        default=1.0, ge=0, le=3600, title="Shortest time between two messages of one uid (s; 0: send every one)"
    )
    affiliation: Affiliation = Field(default="u", title="CoT affiliation of detected objects, tracks and obstacles")
    asset_affiliation: Affiliation = Field(default="u", title="CoT affiliation of the platform's own assets")
    video_base_url: str | None = Field(
        default=None,
        pattern=r"^https?://[^\s]+$",
        title="WHEP base URL for video links ({base}/whep/{asset}/{camera}); default: each camera's whep_url",
    )
    obstacle_gate_m: float = Field(
        default=5.0, gt=0, le=500, title="An obstacle this close to one of the previous report keeps its uid (m)"
    )
    uid_prefix: str = Field(default="INUS", pattern=r"^[A-Za-z0-9_.-]{1,32}$", title="Prefix of every CoT uid")
    multicast_ttl: int = Field(default=1, ge=1, le=255, title="TTL of multicast datagrams")
    tcp_retry_s: float = Field(default=2.0, ge=0, le=300, title="Wait after a failed TCP connection before the next")

    @field_validator("tak_url")
    @classmethod
    def _url(cls, value: str) -> str:
        return check_tak_url(value)

    @field_validator("sources", mode="before")
    @classmethod
    def _split(cls, value: Any) -> Any:
        if isinstance(value, str):
            return [part for part in value.replace(",", " ").split() if part]
        return value

    @field_validator("video_base_url", mode="before")
    @classmethod
    def _strip(cls, value: Any) -> Any:
        if isinstance(value, str):
            return value.rstrip("/") or None
        return value

    def sends(self, source: Source) -> bool:
        """Whether ``source`` is among what the bridge sends."""
        return source in self.sources
